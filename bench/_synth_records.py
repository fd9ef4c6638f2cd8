"""Simulate a Holmes-protocol session with whichever ``sts_monitor`` is first on ``sys.path`` and write
one JSON record per trial (the input of bench/synth_fidelity.py).

Run as a subprocess with ``PYTHONPATH`` set to the tree under test (the current one, or a baseline
checkout of main's synthesiser), so both arms are measured by the same driver. It uses only the
synthesiser API that both arms share (session_plan, session_simulation, nominal_provider) and asks
for the newer parts (foot-shift motions, the optimiser's degree cap) only where they exist.

    python bench/_synth_records.py --out RECORDS.json --cache-dir DIR --seed 2026 --subjects 11
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import time
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np  # noqa: E402

import sts_monitor  # noqa: E402

from sts_monitor.core.synth import motion as mot  # noqa: E402
from sts_monitor.core.synth import optimizer as so  # noqa: E402
from sts_monitor.core.synth import session_plan as sp  # noqa: E402
from sts_monitor.core.synth import session_simulation as ss  # noqa: E402
from sts_monitor.core.synth import three_link_model as tlm  # noqa: E402
from sts_monitor.core.synth.nominal_provider import make_cached_provider  # noqa: E402


def _cpu() -> float:
    r = resource.getrusage(resource.RUSAGE_SELF)
    c = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime + c.ru_utime + c.ru_stime


def _record(t: ss.SimulatedTrial) -> dict:
    r = t.result
    mtp, ankle_h = float(t.body.mtp), float(t.body.ankle_height)
    on, dur = r.spec.true_onset, r.spec.true_duration
    m = (r.t >= on) & (r.t <= on + dur)
    rec = {"subject": t.subject.subject, "strategy": t.plan.strategy, "condition": t.plan.condition,
           "level": t.plan.level, "direction": t.plan.direction, "foot_shift": t.plan.foot_shift,
           "peak_force": t.plan.peak_force, "pull_percent": t.plan.pull_percent, "outcome": r.outcome,
           "duration": float(dur), "events": {k: float(v) for k, v in r.events.items()}}
    if m.sum() >= 3:
        rec["acc_x_min"] = float(r.com_acc[m, 0].min())
        rec["acc_x_max"] = float(r.com_acc[m, 0].max())
        # CoM path over normalised time tau in [0, 1] (51 knots), origin at the ball of the foot on the
        # floor (Holmes's basin coordinates, DESIGN.md §3)
        tau = np.linspace(0.0, 1.0, 51)
        tt = on + tau * dur
        rec["com_path"] = [np.interp(tt, r.t, r.com[:, 0] - mtp).round(5).tolist(),
                           np.interp(tt, r.t, r.com[:, 1] + ankle_h).round(5).tolist()]
    return rec


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", type=Path, required=True)
    ap.add_argument("--cache-dir", type=Path, required=True)
    ap.add_argument("--seed", type=int, default=2026)
    ap.add_argument("--trial-seed", type=int, default=None)
    ap.add_argument("--subjects", type=int, default=11)
    ap.add_argument("--strategies", default="N,MT,QS")
    ap.add_argument("--seat-height", type=float, default=None)
    ap.add_argument("--foot-shifts", default="-0.10,-0.05,0.05,0.10", help="comma list [m]; '' for none")
    a = ap.parse_args()
    shifts = tuple(float(x) for x in a.foot_shifts.split(",") if x.strip())
    cfg = sp.SessionConfig(seed=a.seed, n_subjects=a.subjects, strategies=tuple(a.strategies.split(",")),
                           seat_height=a.seat_height, trial_seed=a.trial_seed, foot_shifts=shifts)
    max_degree = int(getattr(so, "MAX_DEGREE", 7))
    provider = make_cached_provider(a.cache_dir, max_degree, cfg)
    kw = {"shifted": provider.shifted} if hasattr(provider, "shifted") else {}
    w0, c0 = time.monotonic(), _cpu()
    session = ss.simulate_session(cfg, provider, **kw)
    wall, cpu = time.monotonic() - w0, _cpu() - c0
    subjects = sp.draw_subjects(cfg, lambda s, h, m: mot.thighs_horizontal_seat_height(tlm.make_body(s, h, m)))
    records = [_record(t) for t in session.trials]
    out = {"records": records, "subjects": [s.subject for s in subjects],
           "skipped": dict(session.skipped), "excluded": dict(getattr(session, "excluded", {})),
           "nominal_durations": dict(session.nominal_durations), "max_degree": max_degree,
           "wall_s": round(wall, 1), "cpu_s": round(cpu, 1), "code": str(Path(sts_monitor.__file__).parent)}
    a.out.write_text(json.dumps(out))


if __name__ == "__main__":
    main()
