"""Issue 16: how far the synthesised trials are from Holmes et al. 2020's subjects, before and after.

Both arms simulate the same Holmes-protocol session (default: seed 2026, 11 drawn subjects x 3
strategies x 27 trials, per-subject thighs-horizontal stools) with the same driver
(bench/_synth_records.py) in a subprocess each: the *baseline* is main's synthesiser at
``--baseline-rev`` (exported with ``git archive`` into the cache folder), *current* this tree. Each
arm's optimised motions are cached in its own folder under ``--cache-root``; the first run of an arm
starts from an empty cache and times it (the speed goal), a rerun reuses the cache.

Statistics (sts_monitor.core.synth.session_statistics, the same for both arms) against Holmes's
Table 1 (trial time mean/SD per strategy), Fig. 8 (min/max horizontal CoM acceleration), Table 3
(failures per pull level), trials.csv (steps and sits per strategy and pull direction; foot-shift
failures), and the nominal CoM paths against Holmes's average nominal trajectories (controllers.npz,
``lqr_x_nom``: r_x, r_y over %STS per subject and strategy; skipped without the reference data).

Run:  .venv/bin/python bench/synth_fidelity.py [--seed 2026] [--subjects 11] [--figure PNG]
Prints a readable table; the last line is one JSON object.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

REPO = Path(__file__).resolve().parents[1]
if str(REPO) not in sys.path:
    sys.path.insert(0, str(REPO))

from _git_baseline import baseline_tree  # noqa: E402
REF = REPO / ".." / "shared" / "reference" / "sts_sb"
#: main just before issue 16's synthesiser landed (its synth code is that of fe8303a).
BASELINE_REV = "1e9542f"




def _records(arm: str, code_root: Path, args: argparse.Namespace) -> dict:
    """The arm's per-trial records (cached JSON; simulated in a subprocess when missing)."""
    shifts = args.foot_shifts.replace(",", "_") or "none"
    tag = f"{arm}_seed{args.seed}_t{args.trial_seed}_n{args.subjects}_{args.strategies.replace(',', '')}_fs{shifts}"
    out = args.cache_root / f"{tag}.json"
    if out.is_file() and not args.rerun:
        return json.loads(out.read_text())
    cache = args.cache_root / f"nominal_{arm}"
    cold = not cache.is_dir() or not any(cache.glob("*.json"))
    cache.mkdir(parents=True, exist_ok=True)
    env = dict(os.environ, PYTHONPATH=str(code_root), OPENBLAS_NUM_THREADS="1")
    cmd = [sys.executable, str(REPO / "bench" / "_synth_records.py"), "--out", str(out), "--cache-dir", str(cache),
           "--seed", str(args.seed), "--subjects", str(args.subjects), "--strategies", args.strategies,
           f"--foot-shifts={args.foot_shifts}"]
    if args.trial_seed is not None:
        cmd += ["--trial-seed", str(args.trial_seed)]
    print(f"[{arm}] simulating ({'empty' if cold else 'warm'} cache {cache}) ...", flush=True)
    t0 = time.monotonic()
    subprocess.run(cmd, env=env, check=True)
    d = json.loads(out.read_text())
    d["cold_cache"] = cold
    d["run_wall_s"] = round(time.monotonic() - t0, 1)
    out.write_text(json.dumps(d))
    return d


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seed", type=int, default=2026)
    ap.add_argument("--trial-seed", type=int, default=None)
    ap.add_argument("--subjects", type=int, default=11)
    ap.add_argument("--strategies", default="N,MT,QS")
    ap.add_argument("--foot-shifts", default="-0.10,-0.05,0.05,0.10",
                    help="foot shifts [m] of the protocol; '' for none (then no foot-shift statistic)")
    ap.add_argument("--baseline-rev", default=BASELINE_REV)
    ap.add_argument("--cache-root", type=Path, default=Path.home() / ".cache" / "sts_monitor" / "synth_fidelity")
    ap.add_argument("--rerun", action="store_true", help="simulate again even if the arm's records are cached")
    ap.add_argument("--arms", default="current,baseline")
    ap.add_argument("--figure", type=Path, default=None)
    ap.add_argument("--simulate-only", action="store_true", help="make the arms' records, no report")
    args = ap.parse_args()
    args.cache_root.mkdir(parents=True, exist_ok=True)
    arms = {}
    for arm in args.arms.split(","):
        root = REPO if arm == "current" else baseline_tree(args.baseline_rev, args.cache_root)
        arms[arm] = _records(arm, root, args)
    if args.simulate_only:
        return
    from _synth_fidelity_report import report  # bench/ is on sys.path (the script's folder)

    report(arms, args, REF)


if __name__ == "__main__":
    main()
