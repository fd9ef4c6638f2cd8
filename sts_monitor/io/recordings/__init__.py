"""Motion-capture recordings from files: C3D (markers, analog channels, force plates) and OpenSim
``.trc`` (markers) / ``.mot`` (forces and other columns), read into one :class:`Recording`.

The format is taken from the file's suffix (:func:`read_recording`). Positions stay in the file's
units and axes; a :class:`~sts_monitor.core.body.marker_map.MarkerMap` turns them into
sts_monitor's markers (:mod:`sts_monitor.io.recording_import`).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from sts_monitor.errors import StsMonitorError

FloatArray = NDArray[np.float64]


class RecordingError(StsMonitorError):
    """A recording that cannot be read (names the file and what is wrong)."""


@dataclass
class Recording:
    """Markers and channels of one recording.

    Attributes
    ----------
    rate_hz : float
        Marker frame rate.
    labels : list of str
        Marker labels, one per column of ``positions``.
    positions : (N, L, 3) array
        In the file's units (``units``) and axes; NaN where a marker is missing.
    valid : (N, L) bool array
        The file's own visibility (C3D residual >= 0, a non-empty TRC cell).
    channels : dict
        Channel name -> samples at ``channel_rate_hz`` (C3D analog channels in their physical
        units, force-plate forces as ``plateK.Fx``/``.Fy``/``.Fz`` [N], ``.mot`` columns).
    channel_rate_hz : float
    start_s : float
        Time of the first marker frame [s] (a file's first-frame offset).
    """

    source: Path
    rate_hz: float
    labels: list[str]
    positions: FloatArray
    units: str
    valid: NDArray[np.bool_]
    channels: dict[str, FloatArray] = field(default_factory=dict)
    channel_rate_hz: float = 0.0
    channel_start_s: float = 0.0
    start_s: float = 0.0

    @property
    def times(self) -> FloatArray:
        """Marker frame times [s]."""
        return self.start_s + np.arange(self.positions.shape[0]) / self.rate_hz

    @property
    def channel_times(self) -> FloatArray:
        """Channel sample times [s]."""
        n = len(next(iter(self.channels.values()))) if self.channels else 0
        return self.channel_start_s + np.arange(n) / (self.channel_rate_hz or 1.0)

    def channel_at_frames(self, name: str) -> FloatArray:
        """Channel ``name`` averaged over each marker frame (linear interpolation at the frame times
        for a channel slower than the markers).

        Raises
        ------
        RecordingError
            When the channel does not exist, naming the ones that do.
        """
        if name not in self.channels:
            raise RecordingError(f"{self.source}: no channel {name!r}; it has {', '.join(self.channels) or 'none'}")
        x = np.asarray(self.channels[name], dtype=float)
        tc, tf = self.channel_times, self.times
        if self.channel_rate_hz > self.rate_hz * 1.5:  # block means over each frame's interval
            edges = np.concatenate([tf - 0.5 / self.rate_hz, [tf[-1] + 0.5 / self.rate_hz]])
            idx = np.searchsorted(tc, edges)
            sums = np.concatenate([[0.0], np.cumsum(np.nan_to_num(x))])
            counts = np.maximum(np.diff(idx), 1)
            out: FloatArray = (sums[np.minimum(idx[1:], len(x))] - sums[np.minimum(idx[:-1], len(x))]) / counts
            return out
        return np.interp(tf, tc, x)


def read_recording(path: Path | str) -> Recording:
    """Read a ``.c3d``, ``.trc`` or ``.mot`` file (the suffix decides; case does not matter).

    Raises
    ------
    RecordingError
        For another suffix, a missing file or a malformed one.
    """
    p = Path(path)
    if not p.is_file():
        raise RecordingError(f"The recording {p} does not exist")
    suffix = p.suffix.lower()
    if suffix == ".c3d":
        from sts_monitor.io.recordings.c3d import read_c3d

        return read_c3d(p)
    if suffix == ".trc":
        from sts_monitor.io.recordings.opensim import read_trc

        return read_trc(p)
    if suffix in (".mot", ".sto"):
        from sts_monitor.io.recordings.opensim import read_mot

        return read_mot(p)
    raise RecordingError(f"{p}: unknown recording format {p.suffix!r}; use .c3d, .trc or .mot/.sto")
