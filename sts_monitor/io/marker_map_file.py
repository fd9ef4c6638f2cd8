"""Marker maps by name (``plug-in-gait-left``, ``plug-in-gait-right``, ``sts``) or from a lab's YAML file.

A lab describes its own labels once, in a file like this (``config/marker_maps/`` has examples)::

    name: my-lab-left          # shown in diagnostics
    units: mm                  # mm | cm | m (or scale: metres per unit)
    anterior: "+x"             # the lab axis the seated subject faces
    up: "+y"                   # the lab's vertical axis (Y-up capture volumes: +y)
    zero_is_occluded: true     # a marker at exactly (0, 0, 0) is a gap
    markers:                   # sts_monitor marker: one label, or a list whose mean is used
      toe: L_MT2
      heel: L_HEEL
      ankle: L_LMAL
      knee: L_LEPI
      hip: L_GTR
      shoulder: L_ACR
      head: [HEAD_L, HEAD_R]

``--anterior``/``--up``/``--scale`` given on a command line (or as node parameters) override the
file's.
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path
from typing import Any

import yaml

from sts_monitor.core.body.marker_map import MarkerMap, MarkerMapError, identity, plug_in_gait
from sts_monitor.errors import StsMonitorError

UNITS = {"m": 1.0, "cm": 0.01, "mm": 0.001}
BUILT_IN = {"plug-in-gait-left": lambda: plug_in_gait("L"), "plug-in-gait-right": lambda: plug_in_gait("R"),
            "sts": identity}
_KEYS = {"name", "units", "scale", "anterior", "up", "zero_is_occluded", "markers"}


class MarkerMapFileError(StsMonitorError):
    """A marker map file that cannot be read (names the file and the key)."""


def marker_map_from_dict(d: dict[str, Any], where: str = "marker map") -> MarkerMap:
    """A :class:`MarkerMap` from the mapping a YAML file holds (keys of the module docstring)."""
    if not isinstance(d, dict):
        raise MarkerMapFileError(f"{where}: must be a mapping with a 'markers' key")
    unknown = sorted(set(d) - _KEYS)
    if unknown:
        raise MarkerMapFileError(f"{where}: unknown key(s) {', '.join(unknown)}; known: {', '.join(sorted(_KEYS))}")
    markers = d.get("markers")
    if not isinstance(markers, dict):
        raise MarkerMapFileError(f"{where}: 'markers' must map sts_monitor markers to labels")
    if "scale" in d and "units" in d:
        raise MarkerMapFileError(f"{where}: give 'units' or 'scale', not both")
    if "units" in d and str(d["units"]) not in UNITS:
        raise MarkerMapFileError(f"{where}: units {d['units']!r}; use one of {', '.join(UNITS)}")
    scale = float(d["scale"]) if "scale" in d else UNITS[str(d.get("units", "m"))]
    sources = {str(k): tuple(str(x) for x in (v if isinstance(v, list) else [v])) for k, v in markers.items()}
    try:
        return MarkerMap(sources, scale=scale, anterior=str(d.get("anterior", "+x")), up=str(d.get("up", "+z")),
                         zero_is_occluded=bool(d.get("zero_is_occluded", True)), name=str(d.get("name", where)))
    except MarkerMapError as exc:
        raise MarkerMapFileError(f"{where}: {exc}") from exc


def load_marker_map(spec: str | Path, anterior: str | None = None, up: str | None = None,
                    scale: float | None = None) -> MarkerMap:
    """A built-in map by name (:data:`BUILT_IN`) or a YAML file, with optional axis/scale overrides.

    Raises
    ------
    MarkerMapFileError
        For an unknown name, an unreadable file or a bad key, naming it.
    """
    text = str(spec)
    if text in BUILT_IN:
        mm = BUILT_IN[text]()
    else:
        path = Path(text)
        if not path.is_file():
            raise MarkerMapFileError(f"marker map {text!r} is neither a built-in ({', '.join(BUILT_IN)}) "
                                     "nor a file")
        try:
            doc = yaml.safe_load(path.read_text())
        except (OSError, yaml.YAMLError) as exc:
            raise MarkerMapFileError(f"marker map {path} cannot be read: {exc}") from exc
        mm = marker_map_from_dict(doc, str(path))
    changes: dict[str, Any] = {k: v for k, v in (("anterior", anterior), ("up", up), ("scale", scale))
                               if v not in (None, "")}
    if not changes:
        return mm
    try:
        return replace(mm, **changes)
    except MarkerMapError as exc:
        raise MarkerMapFileError(f"marker map {text}: {exc}") from exc
