"""One subject's calibration trials made ready for fitting: CoM, outcome, template and segmentation.

:func:`prepare_subject` runs :func:`~sts_monitor.core.calibration.pipeline.prepare_trial` on every
trial of a subject (marker CoM with the chosen segment model, 2 Hz filter, outcome detection) and
:func:`~sts_monitor.core.calibration.pipeline.segment_group` per strategy (Holmes et al. 2020
Appendix B: nominal template, T and start of every trial, states at the knots). It is the unit of
work of the calibration's process pool, so its task and result are plain picklable values.
"""

from __future__ import annotations

from dataclasses import dataclass

from sts_monitor.core.body import whole_body_com as bc
from sts_monitor.core.calibration import pipeline as cal
from sts_monitor.core.segmentation.offline import Kinematics
from sts_monitor.errors import StsMonitorError


@dataclass(frozen=True)
class SubjectParameters:
    """What the calibration needs to know of a subject."""

    mass_kg: float
    height_m: float
    sex: str = "M"

    def as_dict(self) -> dict[str, float | str]:
        return {"mass_kg": self.mass_kg, "height_m": self.height_m, "sex": self.sex}


@dataclass(frozen=True)
class SubjectPreparation:
    """The task of :func:`prepare_subject`: one subject's trials and how to compute their CoM."""

    subject: str
    inputs: list[cal.TrialInput]
    params: SubjectParameters
    com_source: str  # "markers" or "com" (the recorded /sts/com)
    com_model: str  # segment model of the marker CoM: holmes3 | penacabra5
    anthropometrics: str  # segment table: deleva | winter | pavol
    max_gap_s: float | None  # longest marker gap to fill [s]; None = the default


@dataclass
class PreparedSubject:
    """The segmented trials of one subject per strategy, what was skipped and the notes on the data."""

    subject: str
    groups: dict[str, cal.GroupResult]
    skipped: list[str]
    notes: list[str]


def thin_kinematics(kin: Kinematics) -> Kinematics:
    """Kinematics at 1/4 of the rate (figures and the l(θ) fit do not need 480 Hz)."""
    return Kinematics(kin.t[::4].copy(), kin.pos[::4].copy(), kin.vel[::4].copy(), kin.acc[::4].copy())


def prepare_subject(task: SubjectPreparation) -> PreparedSubject:
    """CoM, outcome and segmentation of one subject's trials (runs in a worker); a trial that cannot
    be prepared is skipped and named."""
    skipped: list[str] = []
    notes: list[str] = []
    tab = bc.segment_table(task.com_model, task.anthropometrics, task.params.sex)
    prepared: dict[str, list[cal.PreparedTrial]] = {}
    for ti in task.inputs:
        try:
            p = cal.prepare_trial(ti, tab, task.com_source, bc.MAX_GAP_S if task.max_gap_s is None else task.max_gap_s)
        except StsMonitorError as exc:
            skipped.append(str(exc))
            continue
        prepared.setdefault(p.strategy, []).append(p)
    groups = {}
    for st, trs in sorted(prepared.items()):
        g = cal.segment_group(trs, task.params.mass_kg, task.subject, st)
        skipped.extend(g.skipped)
        for t in trs:
            notes.extend(n if n.startswith("trial ") else f"trial {t.trial_id}: {n}" for n in t.notes)
        for t in g.trials:  # the raw kinematics are not needed any more; keep what plots need
            t.kin = thin_kinematics(t.kin)
        groups[st] = g
    return PreparedSubject(task.subject, groups, skipped, notes)
