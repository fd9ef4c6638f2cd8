"""C3D files through ezc3d: marker labels and positions, residuals, analog channels, force plates.

ezc3d (pyomeca) reads every C3D processor format (Intel, DEC, MIPS) and parameter layout, applies
the analog scales and offsets, and computes each force plate's force in the lab frame from its
calibration (``extract_forceplat_data``); it also writes C3D, which the tests use to make their
own files. It is imported only when a C3D file is read.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from sts_monitor.io.recordings import Recording, RecordingError


def _ezc3d() -> Any:
    try:
        import ezc3d
    except ImportError as exc:  # pragma: no cover - ezc3d is pinned in requirements/jazzy.txt
        raise RecordingError("reading C3D files needs ezc3d (pip install ezc3d==1.7.2, see requirements/jazzy.txt)"
                             ) from exc
    return ezc3d


def _value(params: dict[str, Any], group: str, name: str, default: Any = None) -> Any:
    try:
        return params[group][name]["value"]
    except KeyError:
        return default


def _labels(params: dict[str, Any], group: str) -> list[str]:
    """LABELS, then LABELS2, LABELS3, ... (C3D keeps at most 255 per parameter)."""
    out = [str(x).strip() for x in _value(params, group, "LABELS", [])]
    k = 2
    while (more := _value(params, group, f"LABELS{k}")) is not None:
        out += [str(x).strip() for x in more]
        k += 1
    return out


def read_c3d(path: Path) -> Recording:
    """Markers (with residual < 0 as not visible), analog channels by label and each force plate's
    force in the lab frame as ``plateK.Fx|Fy|Fz`` (K from 1).

    Raises
    ------
    RecordingError
        When ezc3d cannot read the file or it holds no marker rate.
    """
    ezc3d = _ezc3d()
    try:
        c = ezc3d.c3d(str(path), extract_forceplat_data=True)
    except Exception as exc:  # ezc3d raises plain RuntimeError/IOError; name the file
        try:
            c = ezc3d.c3d(str(path))
        except Exception:
            raise RecordingError(f"{path}: not a readable C3D file ({exc})") from exc
    params = c["parameters"]
    rate = _value(params, "POINT", "RATE")
    if rate is None or len(rate) == 0 or not float(rate[0]) > 0:
        raise RecordingError(f"{path}: POINT:RATE is missing or not positive")
    labels = _labels(params, "POINT")
    pts = np.asarray(c["data"]["points"], dtype=float)  # (4, L, N)
    n_labels = pts.shape[1]
    labels = (labels + [f"marker{i + 1}" for i in range(len(labels), n_labels)])[:n_labels]
    positions = np.transpose(pts[:3], (2, 1, 0)).copy()  # (N, L, 3)
    residuals = np.asarray(c["data"]["meta_points"]["residuals"], dtype=float) if "meta_points" in c["data"] else None
    valid = np.all(np.isfinite(positions), axis=2)
    if residuals is not None and residuals.size:
        valid &= (residuals[0].T >= 0)
    units = str((_value(params, "POINT", "UNITS", ["mm"]) or ["mm"])[0]).strip() or "mm"
    channels: dict[str, np.ndarray] = {}
    analog = np.asarray(c["data"]["analogs"], dtype=float)
    a_rate = float((_value(params, "ANALOG", "RATE", [0.0]) or [0.0])[0])
    if analog.size:
        names = _labels(params, "ANALOG")
        for i in range(analog.shape[1]):
            channels[names[i] if i < len(names) and names[i] else f"analog{i + 1}"] = analog[0, i].copy()
    for k, plate in enumerate(c["data"].get("platform", []) or [], start=1):
        force = np.asarray(plate.get("force", []), dtype=float)
        if force.ndim == 2 and force.shape[0] == 3:
            for j, axis in enumerate("xyz"):
                channels[f"plate{k}.F{axis}"] = force[j].copy()
    first = int(c["header"]["points"].get("first_frame", 0))
    return Recording(source=Path(path), rate_hz=float(rate[0]), labels=labels, positions=positions, units=units,
                     valid=valid, channels=channels, channel_rate_hz=a_rate,
                     channel_start_s=first / float(rate[0]), start_s=first / float(rate[0]))


def write_c3d(path: Path, rate_hz: float, labels: list[str], positions: np.ndarray, units: str = "mm",
              analog: dict[str, np.ndarray] | None = None, analog_rate_hz: float = 0.0) -> None:
    """Write markers ``positions`` (N, L, 3; NaN = missing) and analog channels to a C3D file.

    For exporting to tools that read C3D and for tests; force plates are not written.
    """
    ezc3d = _ezc3d()
    c = ezc3d.c3d()
    c["parameters"]["POINT"]["RATE"]["value"] = np.array([float(rate_hz)])
    c["parameters"]["POINT"]["LABELS"]["value"] = tuple(labels)
    c["parameters"]["POINT"]["UNITS"]["value"] = (units,)
    pos = np.asarray(positions, dtype=float)
    pts = np.ones((4, pos.shape[1], pos.shape[0]))
    pts[:3] = np.transpose(pos, (2, 1, 0))
    c["data"]["points"] = pts
    if analog:
        names = list(analog)
        data = np.stack([np.asarray(analog[n], dtype=float) for n in names])[None]
        c["parameters"]["ANALOG"]["RATE"]["value"] = np.array([float(analog_rate_hz)])
        c["parameters"]["ANALOG"]["LABELS"]["value"] = tuple(names)
        c["parameters"]["ANALOG"]["USED"]["value"] = np.array([len(names)])
        c["data"]["analogs"] = data
    c.write(str(path))
