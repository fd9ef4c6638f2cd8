"""A C3D file written byte by byte from the format's description (C3D.org, "The C3D File Format"),
without ezc3d: Intel processor, floating-point storage, one header block, parameter blocks, data.

The reader (sts_monitor.io.recordings.c3d, through ezc3d) is tested on files this writes, so the
known contents do not pass through the library that reads them.
"""

from __future__ import annotations

import struct
from pathlib import Path

import numpy as np

BLOCK = 512
INTEL = 84


def _chars(text: str) -> bytes:
    return text.encode("ascii")


class _Params:
    """Groups and parameters in the order written; each record's 'next' offset is filled in at the end."""

    def __init__(self) -> None:
        self.records: list[bytes] = []

    def group(self, gid: int, name: str) -> None:
        self.records.append(struct.pack("<bb", len(name), -gid) + _chars(name) + b"\0\0" + b"\0")

    def _param(self, gid: int, name: str, type_code: int, dims: list[int], data: bytes) -> None:
        body = struct.pack("<bB", type_code, len(dims)) + bytes(dims) + data + b"\0"  # no description
        self.records.append(struct.pack("<bb", len(name), gid) + _chars(name) + b"\0\0" + body)

    def int16(self, gid: int, name: str, *values: int) -> None:
        dims = [] if len(values) == 1 else [len(values)]
        self._param(gid, name, 2, dims, struct.pack(f"<{len(values)}h", *values))

    def float32(self, gid: int, name: str, *values: float) -> None:
        dims = [] if len(values) == 1 else [len(values)]
        self._param(gid, name, 4, dims, struct.pack(f"<{len(values)}f", *values))

    def strings(self, gid: int, name: str, values: list[str]) -> None:
        width = max(1, max((len(v) for v in values), default=1))
        data = b"".join(_chars(v.ljust(width)) for v in values)
        self._param(gid, name, -1, [width, len(values)], data)

    def string(self, gid: int, name: str, value: str) -> None:
        self._param(gid, name, -1, [len(value)], _chars(value))

    def pack(self) -> bytes:
        out = bytearray()
        for i, rec in enumerate(self.records):
            name_len = rec[0]
            at = 2 + name_len  # where the int16 'next' offset sits in the record
            nxt = 0 if i == len(self.records) - 1 else len(rec) - at  # counted from the offset word itself
            out += rec[:at] + struct.pack("<h", nxt) + rec[at + 2:]
        return bytes(out)


def write_c3d_bytes(path: Path, rate_hz: float, labels: list[str], positions: np.ndarray, units: str = "mm",
                    analog: dict[str, np.ndarray] | None = None, samples_per_frame: int = 1,
                    plate_corners: np.ndarray | None = None) -> None:
    """Markers ``positions`` (N, L, 3; NaN = invalid, written with residual -1) and analog channels
    (each N * samples_per_frame samples) as a floating-point Intel C3D file.

    ``plate_corners`` (4, 3) [the file's units] adds one type-2 force plate whose Fx Fy Fz Mx My Mz
    are the first six analog channels (FORCE_PLATFORM: USED, TYPE, ZERO, CORNERS, ORIGIN, CHANNEL)."""
    pos = np.asarray(positions, dtype=np.float32)
    n, n_labels = pos.shape[0], pos.shape[1]
    names = list(analog or {})
    chans = np.stack([np.asarray(analog[k], dtype=np.float32) for k in names]) if names else np.zeros((0, 0))
    p = _Params()
    p.group(1, "POINT")
    p.group(2, "ANALOG")
    p.int16(1, "USED", n_labels)
    p.float32(1, "SCALE", -1.0)
    p.float32(1, "RATE", float(rate_hz))
    p.int16(1, "FRAMES", n)
    p.strings(1, "LABELS", labels)
    p.string(1, "UNITS", units)
    p.int16(2, "USED", len(names))
    p.float32(2, "RATE", float(rate_hz * samples_per_frame))
    p.float32(2, "GEN_SCALE", 1.0)
    if names:
        p.strings(2, "LABELS", names)
        p.float32(2, "SCALE", *([1.0] * len(names)))
        p.int16(2, "OFFSET", *([0] * len(names)))
    if plate_corners is not None:
        p.group(3, "FORCE_PLATFORM")
        p.int16(3, "USED", 1)
        p.int16(3, "TYPE", 2)
        p.int16(3, "ZERO", 1, 0)
        corners = np.asarray(plate_corners, dtype=float).reshape(4, 3)
        p._param(3, "CORNERS", 4, [3, 4, 1], struct.pack("<12f", *corners.ravel()))
        p._param(3, "ORIGIN", 4, [3, 1], struct.pack("<3f", 0.0, 0.0, 0.0))
        p._param(3, "CHANNEL", 2, [6, 1], struct.pack("<6h", 1, 2, 3, 4, 5, 6))
    p.int16(1, "DATA_START", 0)  # the data section's first block: known once the parameters' size is
    n_param_blocks = -(-(4 + len(p.pack())) // BLOCK)
    data_start = 2 + n_param_blocks
    p.records.pop()
    p.int16(1, "DATA_START", data_start)  # the same size as the placeholder
    params = p.pack()

    header = np.zeros(256, dtype="<i2")
    header_bytes = bytearray(header.tobytes())
    header_bytes[0], header_bytes[1] = 2, 0x50
    struct.pack_into("<hhhhh", header_bytes, 2, n_labels, len(names) * samples_per_frame, 1, n, 10)
    struct.pack_into("<f", header_bytes, 12, -1.0)
    struct.pack_into("<hh", header_bytes, 16, data_start, samples_per_frame)
    struct.pack_into("<f", header_bytes, 20, float(rate_hz))

    section = bytearray(struct.pack("<BBBB", 1, 0x50, n_param_blocks, INTEL)) + params
    section += b"\0" * (n_param_blocks * BLOCK - len(section))

    frames = bytearray()
    for i in range(n):
        for j in range(n_labels):
            x, y, z = pos[i, j]
            ok = bool(np.all(np.isfinite(pos[i, j])))
            frames += struct.pack("<4f", *(float(v) for v in ((x, y, z) if ok else (0.0, 0.0, 0.0))),
                                  0.0 if ok else -1.0)
        for s in range(samples_per_frame):
            frames += struct.pack(f"<{len(names)}f", *(float(c[i * samples_per_frame + s]) for c in chans))
    frames += b"\0" * (-len(frames) % BLOCK)
    Path(path).write_bytes(bytes(header_bytes) + bytes(section) + bytes(frames))
