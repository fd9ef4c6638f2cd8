"""A small analytic test session: three-link kinematics with min-jerk rises, written as MCAP bags.

Not the project's synthesiser (issue 4): a stand-in for unit tests, whose ground truth is exact
by construction. Link angles move from sitting to standing along a minimum-jerk profile; markers
come from forward kinematics, so the body CoM from markers is known exactly. Steps move the toe
marker; sits reverse the rise half-way.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

FS = 120.0  # low rate keeps the test bags small and quick to write
SHANK, THIGH, HAT, HEAD = 0.43, 0.42, 0.52, 0.25  # hip→shoulder 0.52, shoulder→vertex 0.25


@dataclass
class SynthTrial:
    trial_id: str
    strategy: str
    condition: str
    outcome: str
    duration: float
    onset: float = 1.0
    pull_at: float | None = None
    shift: float = 0.0
    occlude: tuple[str, float, float] | None = None
    lean_amp: float = 0.55
    shank0: float = 1.25
    skew: float = 1.1
    bump: float = 0.0


def minjerk(s: np.ndarray) -> np.ndarray:
    s = np.clip(s, 0.0, 1.0)
    return 10 * s ** 3 - 15 * s ** 4 + 6 * s ** 5


def kinematics(tr: SynthTrial, t: np.ndarray) -> dict[str, np.ndarray]:
    """Marker positions (N, 2) in lab (x, z) for one trial."""
    s = (t - tr.onset) / tr.duration
    if tr.outcome == "sit":
        # rise to 45 % then go back down over the same time
        peak = 0.45
        s = np.where(s < peak, s, np.maximum(2 * peak - s, 0.0))
    m = minjerk(s)
    lean = tr.lean_amp * np.sin(np.pi * minjerk(np.clip(s * tr.skew, 0, 1)))
    if tr.pull_at is not None and tr.bump:
        lean = lean + tr.bump * np.exp(-0.5 * ((t - tr.pull_at - 0.2) / 0.12) ** 2)
    th1 = tr.shank0 + (np.pi / 2 - tr.shank0) * m
    th2 = np.pi + (np.pi / 2 - np.pi) * m
    th3 = np.pi / 2 - lean
    ankle = np.stack([np.full_like(t, 0.10 + tr.shift), np.full_like(t, 0.08)], axis=1)
    e = lambda th: np.stack([np.cos(th), np.sin(th)], axis=1)  # noqa: E731
    knee = ankle + SHANK * e(th1)
    hip = knee + THIGH * e(th2)
    shoulder = hip + HAT * e(th3)
    head = shoulder + HEAD * e(th3)
    toe = np.stack([np.full_like(t, 0.28 + tr.shift), np.full_like(t, 0.02)], axis=1)
    heel = np.stack([np.full_like(t, 0.03 + tr.shift), np.full_like(t, 0.02)], axis=1)
    if tr.outcome == "step":
        ts = tr.onset + 0.7 * tr.duration
        toe = toe.copy()
        toe[:, 0] += 0.25 * minjerk((t - ts) / 0.3)
        heel = heel.copy()
        heel[:, 0] += 0.25 * minjerk((t - ts) / 0.3)
    return {"toe": toe, "heel": heel, "ankle": ankle, "knee": knee, "hip": hip, "shoulder": shoulder, "head": head}


def default_trials(subject: str = "S01", strategies: tuple[str, ...] = ("N",), n_nominal: int = 5,
                   n_pull: int = 6, seed: int = 0) -> list[SynthTrial]:
    rng = np.random.default_rng(seed)
    out: list[SynthTrial] = []
    base = {"N": 1.25, "MT": 1.1, "QS": 2.2}

    def var() -> dict[str, float]:
        return {"lean_amp": 0.55 + 0.06 * rng.standard_normal(), "shank0": 1.25 + 0.04 * rng.standard_normal(),
                "skew": 1.1 + 0.05 * rng.standard_normal()}

    for st in strategies:
        for i in range(n_nominal):
            out.append(SynthTrial(f"{subject}_{st}_nominal_{i + 1:02d}", st, "nominal", "success",
                                  base[st] * (1 + 0.05 * rng.standard_normal()), onset=0.8 + 0.2 * rng.random(),
                                  **var()))
        for i, sh in enumerate((-0.05, 0.05, 0.10)):
            out.append(SynthTrial(f"{subject}_{st}_footshift_{i + 1:02d}", st, "footshift", "success",
                                  base[st] * (1 + 0.05 * rng.standard_normal()), onset=0.9, shift=sh, **var()))
        for i in range(n_pull):
            oc = ["success", "success", "step", "sit", "success", "success"][i % 6]
            d = base[st] * (1 + 0.05 * rng.standard_normal())
            out.append(SynthTrial(f"{subject}_{st}_pull_{i + 1:02d}", st, "pull", oc, d, onset=0.9,
                                  pull_at=0.9 + 0.55 * d, bump=0.1 * rng.standard_normal(), **var()))
    return out


def write_session(path: Path, trials: list[SynthTrial], subject: str = "S01", mass: float = 70.0,
                  height: float = 1.75, sex: str = "M", drop_topics: tuple[str, ...] = (),
                  noise: float = 0.0005, seed: int = 1, com_only: bool = False, foot_label: bool = True) -> Path:
    """Write ``trials`` back to back into one MCAP bag at ``path`` (a folder).

    ``com_only``: no /sts/markers; /sts/com carries the body CoM of the markers (de Leva, 3 segments,
    noise-free) and the TRIAL_START detail the foot (``foot.mtp_x_m``/``mtp_z_m`` at the toe marker,
    heel, ankle; not with ``foot_label=False``), as a lab without markers would record it.
    """
    from sts_monitor.core.body.whole_body_com import com_from_markers, segment_table
    from sts_monitor.io.bags import BagWriter, header, new_msg, point, vector3

    if com_only:
        drop_topics = (*drop_topics, "/sts/markers")
        table = segment_table("holmes3", "deleva", sex)

    rng = np.random.default_rng(seed)
    t_bag = 0.0
    with BagWriter(path) as w:
        for tr in trials:
            length = tr.onset + tr.duration + 1.2
            t = np.arange(0.0, length, 1.0 / FS)
            mk = kinematics(tr, t)
            ns0 = int(round((t_bag + 0.0) * 1e9))
            detail = {"subject": subject, "strategy": tr.strategy, "condition": tr.condition,
                      "outcome": tr.outcome, "mass_kg": mass, "height_m": height, "sex": sex,
                      "true_start_s": tr.onset, "true_T_s": tr.duration}
            if com_only and foot_label:
                detail["foot"] = {"mtp_x_m": float(mk["toe"][0, 0]), "mtp_z_m": float(mk["toe"][0, 1]),
                                  "heel_x_m": float(mk["heel"][0, 0]), "ankle_x_m": float(mk["ankle"][0, 0]),
                                  "ankle_height_m": float(mk["ankle"][0, 1])}
            if com_only:
                com, _, _ = com_from_markers(t, mk, {n: np.ones(t.size, bool) for n in mk}, table)
                com_v = np.gradient(com, t, axis=0)
                com_a = np.gradient(com_v, t, axis=0)
            if "/sts/trial_events" not in drop_topics:
                w.write("/sts/trial_events", "sts_monitor_msgs/msg/TrialEvent", ns0,
                        new_msg("sts_monitor_msgs/msg/TrialEvent", header=header(ns0), trial_id=tr.trial_id,
                                kind=7, percent_sts=float("nan"), detail=json.dumps(detail)))
            names = list(mk)
            for j, tj in enumerate(t):
                ns = ns0 + int(round(tj * 1e9))
                vis = [True] * len(names)
                if tr.occlude is not None:
                    who, a, b = tr.occlude
                    if a <= tj < b:
                        vis[names.index(who)] = False
                if "/sts/markers" not in drop_topics:
                    pts = [point(mk[n][j, 0] + noise * rng.standard_normal(), 0.0,
                                 mk[n][j, 1] + noise * rng.standard_normal()) for n in names]
                    w.write("/sts/markers", "sts_monitor_msgs/msg/MarkerSet", ns,
                            new_msg("sts_monitor_msgs/msg/MarkerSet", header=header(ns), subject=subject,
                                    names=names, positions=pts, visible=np.array(vis, dtype=bool)))
                if com_only:
                    w.write("/sts/com", "sts_monitor_msgs/msg/ComState", ns,
                            new_msg("sts_monitor_msgs/msg/ComState", header=header(ns),
                                    position=point(com[j, 0], 0.0, com[j, 1]),
                                    velocity=vector3(com_v[j, 0], 0.0, com_v[j, 1]),
                                    acceleration=vector3(com_a[j, 0], 0.0, com_a[j, 1]), valid=True, source=1,
                                    filter_lag=0.0, subject=subject))
                if tr.pull_at is not None and "/sts/cable_force" not in drop_topics:
                    f = 19.6 + (150.0 if tr.pull_at <= tj < tr.pull_at + 0.25 else 0.0)
                    w.write("/sts/cable_force", "geometry_msgs/msg/WrenchStamped", ns,
                            new_msg("geometry_msgs/msg/WrenchStamped", header=header(ns),
                                    wrench=new_msg("geometry_msgs/msg/Wrench", force=vector3(f, 0, 0),
                                                   torque=vector3(0, 0, 0))))
            if tr.pull_at is not None and "/sts/trial_events" not in drop_topics:
                ns = ns0 + int(round(tr.pull_at * 1e9))
                w.write("/sts/trial_events", "sts_monitor_msgs/msg/TrialEvent", ns,
                        new_msg("sts_monitor_msgs/msg/TrialEvent", header=header(ns), trial_id=tr.trial_id,
                                kind=2, percent_sts=float("nan"), detail=""))
            nse = ns0 + int(round(t[-1] * 1e9)) + 1
            if "/sts/trial_events" not in drop_topics:
                w.write("/sts/trial_events", "sts_monitor_msgs/msg/TrialEvent", nse,
                        new_msg("sts_monitor_msgs/msg/TrialEvent", header=header(nse), trial_id=tr.trial_id,
                                kind=6, percent_sts=float("nan"), detail=""))
            t_bag += length + 0.5
    return path
