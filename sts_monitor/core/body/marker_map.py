"""A lab's motion-capture markers -> sts_monitor's seven sagittal markers, in metres and REP-103 axes.

sts_monitor's CoM model reads seven markers (``toe``, ``heel``, ``ankle``, ``knee``, ``hip``,
``shoulder``, ``head``; :data:`sts_monitor.core.synth.markers.MARKER_NAMES`) in the lab frame of
DESIGN.md §3 (REP-103: x anterior, z up, metres). A lab's capture names them its own way (Plug-in
Gait: ``LTOE``, ``LHEE``, ``LANK``, ``LKNE``, ...), often in millimetres with the vertical along y.
A :class:`MarkerMap` says, per sts_monitor marker, which of the lab's labels give it (one label, or
several whose mean is used, e.g. the four head markers), the unit scale, the lab's anterior and up
axes, and when a marker counts as occluded. :func:`map_frames` applies it to whole recordings
(vectorised over frames) and the mocap adapter to one frame at a time, with the same code.

References
----------
Holmes et al. 2020 §2.1.2 (the sagittal marker set behind the three-link model); Plug-in Gait's
marker labels as published in Vicon's model documentation (names only).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Mapping, Sequence

import numpy as np
from numpy.typing import NDArray

#: The markers the CoM model reads, in the MarkerSet contract's order.
STS_MARKERS: tuple[str, ...] = ("toe", "heel", "ankle", "knee", "hip", "shoulder", "head")

_AXES = {"x": 0, "y": 1, "z": 2}


class MarkerMapError(ValueError):
    """A marker map that cannot be applied (names the field, label or axis)."""


def axis_vector(spec: str) -> NDArray[np.float64]:
    """The unit vector of a signed axis name: ``+x``, ``-y``, ``z`` (= ``+z``)."""
    s = spec.strip().lower()
    sign = -1.0 if s.startswith("-") else 1.0
    s = s.lstrip("+-")
    if s not in _AXES:
        raise MarkerMapError(f"axis {spec!r}: use one of +x, -x, +y, -y, +z, -z")
    v = np.zeros(3)
    v[_AXES[s]] = sign
    return v


def rotation_to_rep103(anterior: str, up: str) -> NDArray[np.float64]:
    """The rotation taking lab coordinates to REP-103 (x anterior, y left, z up): rows are the lab's
    anterior, left (= up × anterior) and up unit vectors.

    Raises
    ------
    MarkerMapError
        When ``anterior`` and ``up`` are not perpendicular axes.
    """
    a, u = axis_vector(anterior), axis_vector(up)
    if abs(float(a @ u)) > 0.0:
        raise MarkerMapError(f"anterior axis {anterior!r} and up axis {up!r} must be different axes")
    return np.stack([a, np.cross(u, a), u])


@dataclass(frozen=True)
class MarkerMap:
    """How a lab's labelled markers give sts_monitor's seven.

    Attributes
    ----------
    sources : mapping
        sts_monitor marker -> the lab labels whose mean position is that marker (usually one).
    scale : float
        Metres per unit of the lab's positions (0.001 for millimetres).
    anterior, up : str
        The lab's axes pointing anterior (the subject's facing direction when seated) and up,
        e.g. ``+x`` and ``+y`` for a Y-up capture volume.
    zero_is_occluded : bool
        A marker exactly at the origin is occluded (many exports write 0, 0, 0 for a gap).
    name : str
        What the map is called (shown in diagnostics).
    """

    sources: Mapping[str, tuple[str, ...]]
    scale: float = 1.0
    anterior: str = "+x"
    up: str = "+z"
    zero_is_occluded: bool = True
    name: str = "custom"
    _rotation: NDArray[np.float64] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        missing = [m for m in STS_MARKERS if m not in self.sources]
        unknown = [m for m in self.sources if m not in STS_MARKERS]
        if unknown:
            raise MarkerMapError(f"marker map {self.name}: {', '.join(unknown)} are not sts_monitor markers "
                                 f"({', '.join(STS_MARKERS)})")
        if missing:
            raise MarkerMapError(f"marker map {self.name}: no labels for {', '.join(missing)}")
        for m, labels in self.sources.items():
            if not labels or not all(isinstance(x, str) and x for x in labels):
                raise MarkerMapError(f"marker map {self.name}: {m} needs one or more non-empty labels")
        if not (np.isfinite(self.scale) and self.scale > 0):
            raise MarkerMapError(f"marker map {self.name}: scale must be a positive number, got {self.scale!r}")
        object.__setattr__(self, "_rotation", rotation_to_rep103(self.anterior, self.up))

    @property
    def labels(self) -> tuple[str, ...]:
        """Every lab label the map reads."""
        return tuple(dict.fromkeys(x for m in STS_MARKERS for x in self.sources[m]))

    def missing_labels(self, available: Sequence[str]) -> list[str]:
        """The map's labels that ``available`` lacks."""
        have = set(available)
        return [x for x in self.labels if x not in have]

    def to_rep103(self, positions: NDArray[np.float64]) -> NDArray[np.float64]:
        """Lab positions (..., 3) in the lab's units -> REP-103 metres."""
        return (np.asarray(positions, dtype=float) * self.scale) @ self._rotation.T


def map_frames(mm: MarkerMap, labels: Sequence[str], positions: NDArray[np.float64],
               valid: NDArray[np.bool_] | None = None) -> tuple[NDArray[np.float64], NDArray[np.bool_]]:
    """Apply ``mm`` to frames of labelled markers.

    Parameters
    ----------
    labels : sequence of str
        The lab's label of each column.
    positions : (N, L, 3) array
        Positions in the lab's units and axes (NaN where the capture lost the marker).
    valid : (N, L) bool array, optional
        The capture's own visibility (e.g. a C3D residual >= 0); default all.

    Returns
    -------
    positions : (N, 7, 3) array
        sts_monitor's markers (:data:`STS_MARKERS` order) in REP-103 metres; NaN where occluded.
    visible : (N, 7) bool array
        A marker is visible when every label it averages is.

    Raises
    ------
    MarkerMapError
        When a label the map needs is not among ``labels``.
    """
    pos = np.asarray(positions, dtype=float)
    if pos.ndim != 3 or pos.shape[2] != 3 or pos.shape[1] != len(labels):
        raise MarkerMapError(f"positions must be (frames, {len(labels)} labels, 3), got {pos.shape}")
    missing = mm.missing_labels(labels)
    if missing:
        raise MarkerMapError(f"marker map {mm.name}: the recording has no {', '.join(missing)} "
                             f"(it has {', '.join(labels)})")
    ok = np.all(np.isfinite(pos), axis=2)
    if valid is not None:
        ok &= np.asarray(valid, dtype=bool)
    if mm.zero_is_occluded:
        ok &= ~np.all(pos == 0.0, axis=2)
    col = {x: i for i, x in enumerate(labels)}
    n = pos.shape[0]
    out = np.full((n, len(STS_MARKERS), 3), np.nan)
    vis = np.zeros((n, len(STS_MARKERS)), dtype=bool)
    for j, m in enumerate(STS_MARKERS):
        idx = [col[x] for x in mm.sources[m]]
        seen = np.all(ok[:, idx], axis=1)
        mean = np.nan_to_num(pos[:, idx]).mean(axis=1)  # rows where a label is hidden are masked below
        out[:, j] = np.where(seen[:, None], mm.to_rep103(mean), np.nan)
        vis[:, j] = seen
    return out, vis


def plug_in_gait(side: str = "L") -> MarkerMap:
    """Vicon Plug-in Gait labels of one side (``L`` or ``R``), millimetres, the capture's Z up and
    the subject facing +x (set ``anterior`` to the lab's facing axis if it differs).

    ``hip``: Plug-in Gait has no greater-trochanter marker; the mean of the same side's ASIS and
    PSIS (mid-pelvis) stands in for it, a few centimetres above and in front of the hip joint
    centre; ``head``: the mean of the four head markers; ``toe``: the second metatarsal head
    (``*TOE``), the ball of the foot of DESIGN.md §3.
    """
    s = side.upper()
    if s not in ("L", "R"):
        raise MarkerMapError(f"side {side!r}: use L or R")
    return MarkerMap({"toe": (f"{s}TOE",), "heel": (f"{s}HEE",), "ankle": (f"{s}ANK",), "knee": (f"{s}KNE",),
                      "hip": (f"{s}ASI", f"{s}PSI"), "shoulder": (f"{s}SHO",), "head": ("LFHD", "RFHD", "LBHD", "RBHD")},
                     scale=0.001, anterior="+x", up="+z", name=f"plug-in-gait-{s.lower()}")


def identity() -> MarkerMap:
    """sts_monitor's own labels, metres, REP-103: what ``sts/markers`` already carries."""
    return MarkerMap({m: (m,) for m in STS_MARKERS}, name="sts")


def map_frame(mm: MarkerMap, labels: Sequence[str], positions: NDArray[np.float64],
              visible: NDArray[np.bool_]) -> tuple[NDArray[np.float64], NDArray[np.bool_], list[str]]:
    """One live frame through ``mm``: like :func:`map_frames`, but a label the frame lacks (a driver
    that leaves out occluded markers) only hides the markers that need it.

    Returns ``(positions (7, 3), visible (7,), missing labels)``.
    """
    col = {x: i for i, x in enumerate(labels)}
    missing = [x for x in mm.labels if x not in col]
    lab = list(mm.labels)
    pos = np.full((1, len(lab), 3), np.nan)
    vis = np.zeros((1, len(lab)), dtype=bool)
    src = np.asarray(positions, dtype=float).reshape(-1, 3)
    seen = np.asarray(visible, dtype=bool).reshape(-1)
    for k, x in enumerate(lab):
        i = col.get(x)
        if i is not None and i < len(src) and i < len(seen):
            pos[0, k], vis[0, k] = src[i], seen[i]
    out, ok = map_frames(mm, lab, pos, vis)
    return out[0], ok[0], missing
