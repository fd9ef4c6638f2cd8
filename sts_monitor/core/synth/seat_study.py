"""The seat-height study of Norman-Gerum & McPhee: the natural rise of one subject from three seat heights.

A 1.65 m, 60 kg female (their female model; its stature is not stated, so the body is ours) rises
naturally (strategy N) from 42, 46 and 51 cm seats; each motion is optimised to convergence from two
initial durations (3.5 s and 2 s, :func:`optimizer.optimize_sts_multistart`). :func:`run_seat_study`
returns the motions and the table of what the paper compares: the duration, the cost (eq. 6 with the
torque-rate term; eq. 5 alone as ``torque_cost``), the peak hip flexion (their Fig. 8) and the peak
hip-flexion angular velocity (their Fig. 9), the peak joint moments and the constraint errors;
:func:`trends` checks their findings (cost, peak hip flexion and its peak velocity rise as the seat
is lowered). The joint-angle figure is :func:`sts_monitor.plots.synth.plot_joint_angles`.

Two durations: Holmes et al.'s event-defined trial time (App. B: horizontal CoM acceleration 20 % of
its peak to CoM height 99 % of its maximum; every other figure here uses it) and the span from
movement initiation to standing (CoM speed above / back below :data:`SPEED_FRACTION` of its peak),
closer to the Kralj et al. events from initiation to "standing on" that the paper's 1.24 s counts.
Postures are given as knee and hip flexion at 100 %STS and at the end of the rise: the CoM is 1 % below
its maximum height only while knee and hip are still flexed some 15-20 deg (at 5 deg each it is 1-2 mm
below, not the ~9 mm of 1 %), so "upright" is judged at the end of the rise.

References
----------
Norman-Gerum V., McPhee J. J. Biomech. Eng., Results, Figs. 7-9.
Holmes P.D. et al. (2020) R. Soc. Open Sci. 7:191410, Appendix B.
Kralj A., Jaeger R.J., Munih M. (1990) Analysis of standing up and sitting down in humans. J. Biomech. 23:1123-1138.
"""

from __future__ import annotations

from dataclasses import dataclass
from collections.abc import Callable
from typing import Any

import numpy as np

from sts_monitor.core.synth import motion as mot
from sts_monitor.core.synth import optimizer as so
from sts_monitor.core.synth import published_statistics as ps
from sts_monitor.core.synth import three_link_model as tlm

SEAT_HEIGHTS = ps.NG_SEATS
"""Seat heights of the study [m]."""

SUBJECT = ps.NG_BODY
"""Sex, height [m] and mass [kg] of the study's subject."""

TABLE_KEYS = ("seat_m", "duration_s", "span_s", "initial_duration_s", "cost", "torque_cost", "peak_hip_flexion_deg",
              "peak_hip_flexion_velocity_deg_s", "knee_hip_at_100_percent_deg", "knee_hip_at_end_deg", "degree",
              "converged", "max_tip_error_m", "within_strength")
"""Columns of the Markdown table (followed by the peak moments)."""

#: Movement initiation / end: CoM speed above / back below this fraction of its peak.
SPEED_FRACTION = 0.02
#: Knee and hip flexion of an upright stance [deg].
UPRIGHT_DEG = 5.0

Progress = Callable[[str, int, int], None]
"""``(stage, done, total)``: called before each optimisation and once at the end."""


@dataclass
class SeatStudy:
    """The study's subject, its optimised motion per seat height and the table rows."""

    body: tlm.ThreeLinkBody
    motions: dict[float, so.OptimalMotion]
    rows: list[dict[str, Any]]

    def markdown(self) -> list[str]:
        """The table as Markdown lines (header, rule, one row per seat), then the trends."""
        keys = list(TABLE_KEYS)
        lines = ["| " + " | ".join(keys + ["peak moments ankle/knee/hip N m"]) + " |", "|" + "---|" * (len(keys) + 1)]
        for r in self.rows:
            pm = r["peak_moments_nm"]
            lines.append("| " + " | ".join(str(r[k]) for k in keys) + f" | {pm['ankle_pf']}/{pm['knee_ext']}/{pm['hip_ext']} |")
        lines.append("")
        lines += [f"- {name}: {'yes' if ok else 'NO'}" for name, ok in trends(self.rows).items()]
        lines.append(f"- Norman-Gerum & McPhee: {ps.NG_DURATION_46CM_S} s from 46 cm (from {ps.NG_INITIAL_DURATION_46CM_S} s), "
                     f"standing within {ps.NG_MAX_DURATION_S} s from every chair")
        return lines


def _span(ev: mot.MotionEvaluation) -> tuple[float, float]:
    speed = np.hypot(ev.com_vel[:, 0], ev.com_vel[:, 1])
    moving = np.nonzero(speed > SPEED_FRACTION * speed.max())[0]
    return float(ev.t[moving[0]]), float(ev.t[moving[-1]])


def seat_study_rows(body: tlm.ThreeLinkBody, results: dict[float, so.OptimalMotion]) -> list[dict[str, Any]]:
    """Table rows of the seat-height study from ``{seat_height: OptimalMotion}``."""
    rows = []
    for seat, res in sorted(results.items()):
        ev = res.evaluate(0.005)
        lo, hi = body.strength_bounds(ev.theta, ev.dtheta)
        e = mot.motion_events(ev, body.ankle_height)
        ang = tlm.anatomical_angles_deg(ev.theta)
        hip_vel = np.gradient(ang[:, 2], ev.t)
        start, end = _span(ev)
        i100 = min(int(np.searchsorted(ev.t, e.standing)), len(ev.t) - 1)
        i_end = min(int(np.searchsorted(ev.t, end)), len(ev.t) - 1)
        tau = ev.dynamics.tau
        am = tlm.anatomical_moments(tau)
        last = res.history[-1]
        rows.append({
            "seat_m": seat,
            "duration_s": round(e.duration, 3),
            "span_s": round(end - start, 3),
            "initial_duration_s": round(res.initial_duration, 3),
            "seat_off_s_after_onset": round(e.seat_off - e.onset, 3),
            "peak_hip_flexion_deg": round(float(ang[:, 2].max()), 1),
            "peak_hip_flexion_velocity_deg_s": round(float(hip_vel.max()), 1),
            "knee_hip_at_100_percent_deg": [round(float(ang[i100, 1]), 1), round(float(ang[i100, 2]), 1)],
            "knee_hip_at_end_deg": [round(float(ang[i_end, 1]), 1), round(float(ang[i_end, 2]), 1)],
            "cost": round(last.cost, 1),
            "torque_cost": round(last.torque, 1),
            "error_cost": round(last.error, 3),
            "max_tip_error_m": round(float(np.abs(ev.dynamics.error_tip).max()), 4),
            "max_lift_error_n": round(float(ev.dynamics.error_lift.max()), 3),
            "max_slip_error_n": round(float(ev.dynamics.error_slip.max()), 3),
            "max_reach_error_m": round(float(ev.reach_error.max()), 5),
            "peak_moments_nm": {"ankle_pf": round(float(am[:, 0].max()), 1), "knee_ext": round(float(am[:, 1].max()), 1),
                                 "hip_ext": round(float(am[:, 2].max()), 1)},
            "within_strength": bool(np.all(tau >= 1.01 * lo) and np.all(tau <= 1.01 * hi)),
            "degree": int(max(res.paths.degrees)),
            "converged": bool(res.converged),
            "history": [{"degree": int(max(h.degrees)), "cost": round(h.cost, 1), "duration_s": round(h.duration, 3)}
                        for h in res.history],
        })
    return rows


def trends(rows: list[dict[str, Any]]) -> dict[str, bool]:
    """Norman-Gerum & McPhee's findings and the rise's quality, as named checks.

    Cost, peak hip flexion and peak hip-flexion velocity rise as the seat is lowered; every rise ends
    upright; every optimum converged (the stopping rule, not the degree cap) within the strength.
    """
    r = sorted(rows, key=lambda x: -x["seat_m"])  # highest seat first

    def rising(key: str) -> bool:
        vals = [x[key] for x in r]
        return bool(all(b > a for a, b in zip(vals, vals[1:])))

    return {
        "cost rises as the seat is lowered": rising("cost"),
        "peak hip flexion rises as the seat is lowered": rising("peak_hip_flexion_deg"),
        "peak hip-flexion velocity rises as the seat is lowered": rising("peak_hip_flexion_velocity_deg_s"),
        f"upright (knee and hip <= {UPRIGHT_DEG:g} deg) at the end of the rise":
            all(max(x["knee_hip_at_end_deg"]) <= UPRIGHT_DEG for x in r),
        "converged within the strength": all(x["converged"] and x["within_strength"] for x in r),
    }


def run_seat_study(max_degree: int = so.MAX_DEGREE, progress: Progress | None = None) -> SeatStudy:
    """Optimise the natural rise from every seat of :data:`SEAT_HEIGHTS` and tabulate it."""
    body = tlm.make_body(*SUBJECT)
    motions = {}
    for i, seat in enumerate(SEAT_HEIGHTS):
        if progress is not None:
            progress(f"optimising natural rise from {seat * 100:.0f} cm", i, len(SEAT_HEIGHTS))
        motions[seat] = so.optimize_sts_multistart(body, seat, "N", max_degree=max_degree)
    if progress is not None:
        progress("done", len(SEAT_HEIGHTS), len(SEAT_HEIGHTS))
    return SeatStudy(body, motions, seat_study_rows(body, motions))
