"""Holmes et al.'s subjects and trial outcomes from the published data set (``sts_sb``): subjects.json, trials.csv.

``subjects.json`` gives per subject the sex, stature and mass (``model_mass_kg``, the mass the
published controllers were fitted with); the synthesiser can simulate exactly these eleven people.
``trials.csv`` holds every trial's outcome; :func:`direction_tallies` counts cable pulls, steps and
sits per strategy and pull direction (the first word of the ``notes`` column: "front"/"forward" or
"back"), the figures :data:`sts_monitor.core.synth.published_statistics.TRIALS_BY_DIRECTION` quotes.

Data: Holmes P.D. et al. (2020), doi 10.7302/mhjr-k798, CC BY 4.0.
"""

from __future__ import annotations

import csv
import json
from dataclasses import dataclass
from pathlib import Path

from sts_monitor.errors import StsMonitorError


class ReferenceSubjectsError(StsMonitorError):
    """A missing or malformed subjects.json or trials.csv."""


@dataclass(frozen=True)
class MeasuredSubject:
    """One subject of the data set: id (``S01``), sex, stature [m] and mass [kg]."""

    subject: str
    sex: str
    height: float
    mass: float


def read_subjects(path: str | Path) -> list[MeasuredSubject]:
    """The subjects of a ``subjects.json`` (the file itself or its folder), in id order."""
    p = Path(path)
    if p.is_dir():
        p = p / "subjects.json"
    if not p.is_file():
        raise ReferenceSubjectsError(f"subjects file {p} does not exist")
    try:
        rows = json.loads(p.read_text(encoding="utf-8"))["subjects"]
    except (json.JSONDecodeError, KeyError, TypeError) as exc:
        raise ReferenceSubjectsError(f"{p}: not a subjects.json with a 'subjects' object ({exc})") from None
    out = []
    for key in sorted(rows):
        r = rows[key]
        try:
            out.append(MeasuredSubject(str(key), str(r["sex"]), float(r["height_m"]), float(r["model_mass_kg"])))
        except (KeyError, TypeError, ValueError) as exc:
            raise ReferenceSubjectsError(f"{p}: subject {key} lacks sex, height_m or model_mass_kg ({exc})") from None
        if out[-1].sex not in ("F", "M"):
            raise ReferenceSubjectsError(f"{p}: subject {key} has sex {out[-1].sex!r}, expected 'F' or 'M'")
    if not out:
        raise ReferenceSubjectsError(f"{p}: no subjects")
    return out


def _direction(note: str) -> str:
    n = note.strip().lower()
    if n.startswith(("front", "forward")):
        return "forward"
    if n.startswith("back"):
        return "backward"
    return ""


def direction_tallies(path: str | Path, basin_type: str = "InputBounds") -> dict[str, dict[str, tuple[int, int, int]]]:
    """``{strategy: {direction: (pulls, steps, sits)}}`` over the cable-pull rows of a trials.csv."""
    p = Path(path)
    if p.is_dir():
        p = p / "trials.csv"
    if not p.is_file():
        raise ReferenceSubjectsError(f"trials file {p} does not exist")
    out: dict[str, dict[str, list[int]]] = {}
    with open(p, newline="", encoding="utf-8") as fh:
        for line, row in enumerate(csv.DictReader(fh), start=2):
            if row.get("basin_type") != basin_type or not str(row.get("condition", "")).startswith("pull"):
                continue
            d = _direction(row.get("notes", ""))
            if not d:
                raise ReferenceSubjectsError(f"{p} line {line}: pull trial without a direction in its notes")
            cell = out.setdefault(row["strategy"], {}).setdefault(d, [0, 0, 0])
            cell[0] += 1
            cell[1] += row["label"] == "6"
            cell[2] += row["label"] == "7"
    return {st: {d: (v[0], v[1], v[2]) for d, v in rows.items()} for st, rows in out.items()}
