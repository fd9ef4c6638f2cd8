"""OpenSim's text formats: ``.trc`` marker trajectories and ``.mot``/``.sto`` storage files (forces,
CoM trajectories, any named columns), read and written with plain numpy.

TRC: tab-separated; line 3 holds ``DataRate CameraRate NumFrames NumMarkers Units ...`` values,
line 4 the marker names (each over three columns), line 5 the ``X1 Y1 Z1 ...`` headers, then one
row per frame starting with the frame number and the time; an empty cell is a missing marker.
OpenSim's own convention is Y up. MOT/STO: header lines up to ``endheader``, then a row of column
names starting with ``time`` and rows of numbers.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from sts_monitor.io.recordings import FloatArray, Recording, RecordingError


def _float(cell: str) -> float:
    cell = cell.strip()
    if not cell:
        return float("nan")
    return float(cell)


def read_trc(path: Path) -> Recording:
    """Markers of a ``.trc`` file (positions in its ``Units``, its axes; missing cells NaN)."""
    lines = Path(path).read_text().splitlines()
    if len(lines) < 6:
        raise RecordingError(f"{path}: too short for a TRC file (needs 5 header lines and data)")
    keys = lines[1].split("\t")
    vals = lines[2].split("\t")
    head = {k.strip(): v.strip() for k, v in zip(keys, vals)}
    try:
        rate = float(head.get("DataRate") or head["CameraRate"])
    except (KeyError, ValueError) as exc:
        raise RecordingError(f"{path}: line 3 has no DataRate") from exc
    names = [c.strip() for c in lines[3].split("\t")[2::3]]
    names = [n for n in names if n]
    rows = [ln.split("\t") for ln in lines[5:] if ln.strip()]
    n_markers = int(head.get("NumMarkers", len(names)) or len(names))
    if len(names) < n_markers:
        raise RecordingError(f"{path}: {n_markers} markers declared, {len(names)} names on line 4")
    names = names[:n_markers]
    try:
        data = np.array([[_float(c) for c in (r + [""] * (2 + 3 * n_markers - len(r)))[:2 + 3 * n_markers]]
                         for r in rows])
    except ValueError as exc:
        raise RecordingError(f"{path}: a data row is not numeric ({exc})") from exc
    if data.size == 0:
        raise RecordingError(f"{path}: no frames")
    pos = data[:, 2:].reshape(len(rows), n_markers, 3)
    t = data[:, 1]
    return Recording(source=Path(path), rate_hz=rate, labels=names, positions=pos,
                     units=head.get("Units", "mm") or "mm", valid=np.all(np.isfinite(pos), axis=2),
                     start_s=float(t[0]) if np.isfinite(t[0]) else 0.0)


def write_trc(path: Path, rate_hz: float, labels: list[str], positions: FloatArray, units: str = "mm",
              start_s: float = 0.0) -> None:
    """Write markers (N, L, 3; NaN = missing, an empty cell) as a ``.trc`` file."""
    pos = np.asarray(positions, dtype=float)
    n, L = pos.shape[:2]
    out = [f"PathFileType\t4\t(X/Y/Z)\t{Path(path).name}",
           "DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\tOrigDataRate\tOrigDataStartFrame\tOrigNumFrames",
           f"{rate_hz:g}\t{rate_hz:g}\t{n}\t{L}\t{units}\t{rate_hz:g}\t1\t{n}",
           "Frame#\tTime\t" + "\t".join(f"{x}\t\t" for x in labels),
           "\t\t" + "\t".join(f"X{i + 1}\tY{i + 1}\tZ{i + 1}" for i in range(L)),
           ""]
    for k in range(n):
        cells = ["" if not np.isfinite(v) else f"{v:.5f}" for v in pos[k].ravel()]
        out.append(f"{k + 1}\t{start_s + k / rate_hz:.6f}\t" + "\t".join(cells))
    Path(path).write_text("\n".join(out) + "\n")


def read_mot(path: Path) -> Recording:
    """The columns of a ``.mot``/``.sto`` file as channels (a recording without markers)."""
    lines = Path(path).read_text().splitlines()
    try:
        end = next(i for i, ln in enumerate(lines) if ln.strip().lower() == "endheader")
    except StopIteration:
        raise RecordingError(f"{path}: no 'endheader' line (not an OpenSim storage file)") from None
    if end + 1 >= len(lines):
        raise RecordingError(f"{path}: no column names after endheader")
    cols = lines[end + 1].split()
    if not cols or cols[0].lower() != "time":
        raise RecordingError(f"{path}: the first column after endheader must be 'time', got {cols[:1]}")
    try:
        data = np.array([[float(x) for x in ln.split()] for ln in lines[end + 2:] if ln.strip()])
    except ValueError as exc:
        raise RecordingError(f"{path}: a data row is not numeric ({exc})") from exc
    if data.ndim != 2 or data.shape[0] < 2 or data.shape[1] != len(cols):
        raise RecordingError(f"{path}: expected rows of {len(cols)} numbers")
    t = data[:, 0]
    dt = np.diff(t)
    if not np.all(dt > 0):
        raise RecordingError(f"{path}: time must increase")
    rate = 1.0 / float(np.median(dt))
    return Recording(source=Path(path), rate_hz=rate, labels=[], positions=np.zeros((len(t), 0, 3)), units="",
                     valid=np.zeros((len(t), 0), dtype=bool),
                     channels={c: data[:, i].copy() for i, c in enumerate(cols) if i > 0},
                     channel_rate_hz=rate, channel_start_s=float(t[0]), start_s=float(t[0]))


def write_mot(path: Path, times: FloatArray, columns: dict[str, FloatArray], name: str = "forces") -> None:
    """Write named columns over ``times`` as an OpenSim ``.mot`` file."""
    t = np.asarray(times, dtype=float)
    names = list(columns)
    out = [name, "version=1", f"nRows={len(t)}", f"nColumns={len(names) + 1}", "inDegrees=no", "endheader",
           "\t".join(["time", *names])]
    data = np.column_stack([t, *(np.asarray(columns[c], dtype=float) for c in names)])
    out += ["\t".join(f"{v:.6f}" for v in row) for row in data]
    Path(path).write_text("\n".join(out) + "\n")
