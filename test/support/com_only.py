"""A CoM-only session bag: what an external real-time CoM source (OpenSim RT, force-plate
integration) gives, /sts/com with SOURCE_DIRECT, optionally a toe-only MarkerSet for step detection."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from live_trials import ORIGIN, make_trial
from sts_monitor.io.bags import BagWriter, header, new_msg, point, vector3

T_COM = "sts_monitor_msgs/msg/ComState"


def write_com_only_bag(path: Path, valid: bool = True, toe: bool = False) -> int:
    """One trial's CoM on /sts/com (SOURCE_DIRECT), optionally a toe-only MarkerSet beside it."""
    tr = make_trial(1.0, push=8.0)
    start = int(100e9)
    with BagWriter(path) as w:
        w.write("/sts/trial_events", "sts_monitor_msgs/msg/TrialEvent", start,
                new_msg("sts_monitor_msgs/msg/TrialEvent", header=header(start, "world"), trial_id="S99_N_001", kind=7,
                        percent_sts=float("nan"), detail='{"strategy": "N"}'))
        for i in range(len(tr.t)):
            ns = start + int(round(tr.t[i] * 1e9))
            p = tr.pos[i] + np.array(ORIGIN)
            v, a = tr.vel[i], tr.acc[i]
            w.write("/sts/com", T_COM, ns, new_msg(T_COM, header=header(ns, "world"), position=point(p[0], 0.0, p[1]),
                                                   velocity=vector3(v[0], 0.0, v[1]), acceleration=vector3(a[0], 0.0, a[1]),
                                                   valid=valid, source=1, filter_lag=0.0, subject="S99"))
            if toe:
                w.write("/sts/markers", "sts_monitor_msgs/msg/MarkerSet", ns,
                        new_msg("sts_monitor_msgs/msg/MarkerSet", header=header(ns, "world"), subject="S99",
                                names=["toe"], positions=[point(ORIGIN[0], 0.0, ORIGIN[1])],
                                visible=np.ones(1, dtype=bool)))
    return len(tr.t)
