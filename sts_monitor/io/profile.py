"""Subject profile files (DESIGN.md §5): one versioned ``.npz`` per subject, written by ``sts-monitor fit``.

Layout of the ``.npz`` (all arrays float64 unless said; ``S`` steps, ``P`` generators, ``K`` template knots)::

    metadata                                   0-d unicode array: a JSON object, see below
    strategies/<ST>/template_t                 (K,)    %STS knots of the nominal template, 0..1
    strategies/<ST>/template_pos               (K, 2)  [r_x, r_y] m, basin coordinates (origin = ball of foot)
    strategies/<ST>/template_vel               (K, 2)  [v_x, v_y] m/s, physical, at T_nom
    strategies/<ST>/template_acc               (K, 2)  [a_x, a_y] m/s^2, physical, at T_nom
    strategies/<ST>/basins/<CTRL>/times        (S+1,)  %STS knots bounding the sets
    strategies/<ST>/basins/<CTRL>/centers      (S, 4)  zonotope centres, state [r_x, T v_x, r_y, T v_y]
    strategies/<ST>/basins/<CTRL>/generators   (S, 4, P) zero-padded generators
    strategies/<ST>/online/dilation            (S,)    optional: per-set dilation of the online judgement
                                               (>= 1; core.profile), metadata "online"
    maps/<MODEL>/<KEY>                         any array of BalanceMap.to_arrays() (MODEL: simple, inertia_variable);
                                               NaN allowed here (no boundary crossing), inf never

``<ST>`` is ``N`` | ``MT`` | ``QS``; ``<CTRL>`` is ``inputbounds`` | ``fffb`` | ``lqr`` | ``naive``.
Set ``k`` of a basin covers ``[times[k], times[k+1]]`` (DESIGN.md §3): a time-interval set for
Input Bounds, FF+FB and LQR; for ``naive`` (``kind = "time_point"``) the box around the successful
states at ``times[k]``, used over that step as in the paper's check.

Maps: ``maps/<MODEL>/<KEY>`` are the arrays of ``BalanceMap.to_arrays()``; the metadata's
``maps[MODEL].scalars`` holds ``"meta"`` (its JSON dict) and ``"length_fit"`` (the l(θ) fit, also in
``meta.info``). Profiles whose scalars are the map's JSON dict itself (not nested under ``"meta"``)
load too.

``metadata`` JSON::

    {"version": PROFILE_VERSION, "subject": "S01", "mass_kg": 70.0, "height_m": 1.75, "sex": "M",
     "foot": {"foot_length", "heel_x", "toe_x", "ankle_x", "ankle_height"},   # m, basin coordinates
     "origin_lab": [x, z],            # m, lab position (REP-103 x, z) of the basin origin
     "strategies": {"N": {"T_nom", "peak_ax", "onset_fraction", "n_trials",
                          "basins": {"inputbounds": {"kind": "time_interval", "controller": "inputbounds"}}}},
     "maps": {"simple": {"arrays": [KEY, ...], "scalars": {...JSON values...}}},
     "provenance": {...free JSON: source bags, trial ids, software version, created...}}

The file is read into and written from the types of :mod:`sts_monitor.core.profile`::

    prof = load_profile("profiles/S01.npz")           # SubjectProfile
    b = prof.strategies["N"].basins["inputbounds"]    # StabilityBasin
    live = b.live()                                   # its per-sample form, as the monitor uses it
    live.gauge_at_step(live.step_at(t), x)            # gauge of state x at %STS t

To go from a lab CoM (x, z) to basin coordinates: ``r_x = x - origin_lab[0]``, ``r_y = z - origin_lab[1]``.
"""

from __future__ import annotations

import dataclasses
import json
import math
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from sts_monitor.core.balance_map.query import BalanceMap
from sts_monitor.core.basin.stability_basin import StabilityBasin
from sts_monitor.core.profile import OnlineCalibration
from sts_monitor.core.profile import (
    FOOT_KEYS,
    FootGeometry,
    JsonValue,
    StrategyProfile,
    SubjectProfile,
)
from sts_monitor.core.segmentation.offline import Template
from sts_monitor.errors import StsMonitorError
from sts_monitor.core.vocabulary import CONTROLLERS, STRATEGIES

PROFILE_VERSION = 1
_BASIN_KINDS = ("time_interval", "time_point")


class ProfileError(StsMonitorError):
    """A subject profile cannot be written or read; the message names the file and the key."""


def _jsonable(v: Any) -> JsonValue:
    """``v`` with numpy scalars and tuples turned into JSON types."""
    if isinstance(v, np.generic):
        return _jsonable(v.item())
    if isinstance(v, Mapping):
        return {str(k): _jsonable(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_jsonable(x) for x in v]
    if v is None or isinstance(v, (bool, int, float, str)):
        return v
    raise TypeError(f"{type(v).__name__} is not JSON data")


def _check_array(name: str, path: Path, a: object, shape: tuple[int | None, ...],
                 allow_nan: bool = False) -> NDArray[np.float64]:
    """``a`` as a float array of ``shape`` (None: any length), finite (NaN allowed if asked)."""
    try:
        arr = np.asarray(a, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ProfileError(f"{path}: key {name!r} is not numeric: {exc}") from None
    if arr.ndim != len(shape) or any(s is not None and s != d for s, d in zip(shape, arr.shape)):
        want = "(" + ", ".join("?" if s is None else str(s) for s in shape) + ")"
        raise ProfileError(f"{path}: key {name!r} has shape {arr.shape}, expected {want}")
    bad = np.isinf(arr) if allow_nan else ~np.isfinite(arr)
    if np.any(bad):
        raise ProfileError(f"{path}: key {name!r} holds non-finite values")
    return arr


def _check_number(path: Path, where: str, key: str, v: object, positive: bool = False) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float, np.floating, np.integer)) or not math.isfinite(float(v)):
        raise ProfileError(f"{path}: {where} field {key!r} = {v!r} is not a finite number")
    if positive and float(v) <= 0:
        raise ProfileError(f"{path}: {where} field {key!r} = {v!r} must be positive")
    return float(v)


def _check_basin(prefix: str, path: Path, times: object, centers: object, generators: object,
                 kind: str) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    t = _check_array(prefix + "times", path, times, (None,))
    S = t.shape[0] - 1
    if S < 1 or np.any(np.diff(t) <= 0):
        raise ProfileError(f"{path}: key {prefix + 'times'!r} must be increasing with at least 2 knots")
    c = _check_array(prefix + "centers", path, centers, (S, 4))
    g = _check_array(prefix + "generators", path, generators, (S, 4, None))
    if kind not in _BASIN_KINDS:
        raise ProfileError(f"{path}: basin {prefix!r} has kind {kind!r}; expected 'time_interval' or 'time_point'")
    return t, c, g


def _check_template(pre: str, path: Path, name: str, tpl: Template) -> None:
    t = _check_array(pre + "template_t", path, tpl.t, (None,))
    K = t.shape[0]
    for key, arr in (("template_pos", tpl.pos), ("template_vel", tpl.vel), ("template_acc", tpl.acc)):
        _check_array(pre + key, path, arr, (K, 2))
    where = f"strategy {name}"
    _check_number(path, where, "T_nom", tpl.T_nom, positive=True)
    _check_number(path, where, "peak_ax", tpl.peak_ax)
    _check_number(path, where, "onset_fraction", tpl.onset_fraction)


# ------------------------------------------------------------------------------------------ write
def _strategy_arrays(name: str, sp: StrategyProfile, path: Path,
                     arrays: dict[str, NDArray[np.float64]]) -> dict[str, JsonValue]:
    """Check ``sp``, add its arrays under ``strategies/<name>/``; returns its metadata."""
    if name not in STRATEGIES:
        raise ProfileError(f"{path}: unknown strategy {name!r}; expected one of {STRATEGIES}")
    pre = f"strategies/{name}/"
    tpl = sp.template
    _check_template(pre, path, name, tpl)
    for key, arr in (("template_t", tpl.t), ("template_pos", tpl.pos), ("template_vel", tpl.vel),
                     ("template_acc", tpl.acc)):
        arrays[pre + key] = np.asarray(arr, dtype=float)
    bmeta: dict[str, JsonValue] = {}
    for ctrl, b in sp.basins.items():
        if ctrl not in CONTROLLERS:
            raise ProfileError(f"{path}: strategy {name} has unknown controller {ctrl!r}; expected {CONTROLLERS}")
        bp = f"{pre}basins/{ctrl}/"
        t, c, g = _check_basin(bp, path, b.times, b.centers, b.generators, b.kind)
        arrays[bp + "times"], arrays[bp + "centers"], arrays[bp + "generators"] = t, c, g
        bmeta[ctrl] = {"kind": b.kind, "controller": ctrl}
    meta: dict[str, JsonValue] = {"T_nom": float(tpl.T_nom), "peak_ax": float(tpl.peak_ax),
                                  "onset_fraction": float(tpl.onset_fraction), "n_trials": int(sp.n_trials),
                                  "basins": bmeta}
    if sp.online is not None:
        oc = sp.online
        if oc.controller not in sp.basins:
            raise ProfileError(f"{path}: strategy {name}: the online calibration is for the {oc.controller!r} basin, "
                               f"which the strategy does not have")
        bad = oc.problems(sp.basins[oc.controller].n_sets)
        if bad:
            raise ProfileError(f"{path}: strategy {name}: online calibration: {bad[0]}")
        arrays[pre + "online/dilation"] = np.asarray(oc.dilation, dtype=float)
        meta["online"] = {"controller": oc.controller, "step_height": float(oc.step_height)}
    return meta


def _map_arrays(model: str, bm: BalanceMap, path: Path, arrays: dict[str, NDArray[np.float64]]) -> dict[str, JsonValue]:
    """Add the map's arrays under ``maps/<model>/``; returns its metadata (array keys, JSON scalars)."""
    arr, meta = bm.to_arrays()
    keys: list[JsonValue] = []
    for key, a in arr.items():
        arrays[f"maps/{model}/{key}"] = _check_array(f"maps/{model}/{key}", path, a, (None,) * a.ndim, allow_nan=True)
        keys.append(key)
    scalars: dict[str, JsonValue] = {"meta": _jsonable(meta)}
    if "length_fit" in bm.info:
        scalars["length_fit"] = _jsonable(bm.info["length_fit"])
    return {"arrays": keys, "scalars": scalars}


def save_profile(profile: SubjectProfile, path: Path | str) -> Path:
    """Write ``profile`` to ``path`` (``.npz``) after checking it; returns the path written.

    Raises
    ------
    ProfileError
        Naming the field that is missing, mis-shaped or not finite.
    """
    path = Path(path)
    if path.suffix != ".npz":
        raise ProfileError(f"{path}: a subject profile must be an .npz file")
    arrays: dict[str, NDArray[np.float64]] = {}
    strat_meta = {name: _strategy_arrays(name, sp, path, arrays) for name, sp in profile.strategies.items()}
    maps_meta = {model: _map_arrays(model, bm, path, arrays) for model, bm in profile.maps.items()}
    for key, value in (("mass_kg", profile.mass_kg), ("height_m", profile.height_m)):
        _check_number(path, "subject", key, value, positive=True)
    foot = {k: _check_number(path, "foot", k, v) for k, v in dataclasses.asdict(profile.foot).items()}
    try:
        provenance = _jsonable(profile.provenance)
    except TypeError as exc:
        raise ProfileError(f"{path}: provenance is not JSON data: {exc}") from None
    meta = {"version": PROFILE_VERSION, "subject": profile.subject, "mass_kg": float(profile.mass_kg),
            "height_m": float(profile.height_m), "sex": profile.sex, "foot": foot,
            "origin_lab": [float(profile.origin_lab[0]), float(profile.origin_lab[1])],
            "strategies": strat_meta, "maps": maps_meta, "provenance": provenance}
    path.parent.mkdir(parents=True, exist_ok=True)
    npz: dict[str, NDArray[Any]] = dict(arrays)
    npz["metadata"] = np.array(json.dumps(meta))
    with open(path, "wb") as fh:
        np.savez_compressed(fh, **npz)  # type: ignore[arg-type]  # numpy's stub types **kwds as allow_pickle
    return path


# ------------------------------------------------------------------------------------------- read
def _read_strategy(name: str, sm: Mapping[str, Any], path: Path,
                   get: Callable[[str], NDArray[np.float64]]) -> StrategyProfile:
    pre = f"strategies/{name}/"
    where = f"strategy {name}"
    missing = [k for k in ("T_nom", "peak_ax") if k not in sm]
    if missing:
        raise ProfileError(f"{path}: metadata of strategy {name} lacks {missing[0]!r}")
    tpl = Template(t=get(pre + "template_t"), pos=get(pre + "template_pos"), vel=get(pre + "template_vel"),
                   acc=get(pre + "template_acc"), T_nom=_check_number(path, where, "T_nom", sm["T_nom"], positive=True),
                   peak_ax=_check_number(path, where, "peak_ax", sm["peak_ax"]),
                   onset_fraction=_check_number(path, where, "onset_fraction", sm.get("onset_fraction", 0.2)))
    _check_template(pre, path, name, tpl)
    basins: dict[str, StabilityBasin] = {}
    for ctrl, bm in sm.get("basins", {}).items():
        if ctrl not in CONTROLLERS:
            raise ProfileError(f"{path}: strategy {name} has unknown controller {ctrl!r}; expected {CONTROLLERS}")
        bp = f"{pre}basins/{ctrl}/"
        kind = bm.get("kind", "time_interval")
        t, c, g = _check_basin(bp, path, get(bp + "times"), get(bp + "centers"), get(bp + "generators"), kind)
        try:
            basins[ctrl] = StabilityBasin(t, c, g, kind, {"controller": str(bm.get("controller", ctrl))})
        except StsMonitorError as exc:
            raise ProfileError(f"{path}: basin {bp!r}: {exc}") from None
    online = None
    if isinstance(sm.get("online"), dict):
        om = sm["online"]
        oc = OnlineCalibration(dilation=get(pre + "online/dilation"), controller=str(om.get("controller", "inputbounds")),
                               step_height=_check_number(path, where, "online.step_height", om.get("step_height", 2.0)))
        if oc.controller not in basins:
            raise ProfileError(f"{path}: strategy {name}: the online calibration is for the {oc.controller!r} basin, "
                               f"which the file does not have")
        bad = oc.problems(basins[oc.controller].n_sets)
        if bad:
            raise ProfileError(f"{path}: key {pre}online/dilation: {bad[0]}")
        online = oc
    return StrategyProfile(strategy=name, template=tpl, basins=basins, n_trials=int(sm.get("n_trials", 0)),
                           online=online)


def _read_map(model: str, mm: Mapping[str, Any], path: Path, get: Callable[[str], NDArray[np.float64]]) -> BalanceMap:
    arrays = {}
    for key in mm.get("arrays", []):
        a = get(f"maps/{model}/{key}")
        arrays[key] = _check_array(f"maps/{model}/{key}", path, a, (None,) * a.ndim, allow_nan=True)
    scalars = mm.get("scalars", {})
    meta = scalars["meta"] if isinstance(scalars.get("meta"), dict) else scalars  # older files: not nested
    try:
        return BalanceMap.from_arrays(arrays, meta)
    except StsMonitorError as exc:
        raise ProfileError(f"{path}: map {model!r} (keys maps/{model}/...): {exc}") from None


def load_profile(path: Path | str) -> SubjectProfile:
    """Read and check a profile written by :func:`save_profile`.

    Raises
    ------
    ProfileError
        If the file is absent or unreadable, the version differs from :data:`PROFILE_VERSION`, or a
        key is missing, mis-shaped or not finite (the message names the key and the file).
    """
    path = Path(path)
    if not path.is_file():
        raise ProfileError(f"The profile {path} does not exist")
    try:
        with np.load(path, allow_pickle=False) as z:
            data = {k: z[k] for k in z.files}
    except Exception as exc:
        raise ProfileError(f"The profile {path} cannot be read as .npz: {exc}") from exc
    if "metadata" not in data:
        raise ProfileError(f"{path}: key 'metadata' is missing (not a subject profile?)")
    try:
        meta = json.loads(str(data["metadata"]))
    except json.JSONDecodeError as exc:
        raise ProfileError(f"{path}: key 'metadata' is not valid JSON: {exc}") from None
    if not isinstance(meta, dict):
        raise ProfileError(f"{path}: key 'metadata' is not a JSON object")
    if meta.get("version") != PROFILE_VERSION:
        raise ProfileError(f"{path}: profile version {meta.get('version')!r}, this software reads {PROFILE_VERSION}")

    def get(key: str) -> NDArray[np.float64]:
        if key not in data:
            raise ProfileError(f"{path}: key {key!r} is missing")
        try:
            return np.asarray(data[key], dtype=float)
        except (TypeError, ValueError) as exc:
            raise ProfileError(f"{path}: key {key!r} is not numeric: {exc}") from None

    for k in ("subject", "mass_kg", "height_m", "sex", "foot", "origin_lab", "strategies"):
        if k not in meta:
            raise ProfileError(f"{path}: metadata field {k!r} is missing")
    strategies = {name: _read_strategy(name, sm, path, get) for name, sm in meta["strategies"].items()}
    maps = {model: _read_map(model, mm, path, get) for model, mm in meta.get("maps", {}).items()}
    missing = [k for k in FOOT_KEYS if k not in meta["foot"]]
    if missing:
        raise ProfileError(f"{path}: metadata field 'foot' lacks {missing}")
    foot = FootGeometry(**{k: _check_number(path, "foot", k, meta["foot"][k]) for k in FOOT_KEYS})
    return SubjectProfile(subject=str(meta["subject"]), mass_kg=float(meta["mass_kg"]),
                          height_m=float(meta["height_m"]), sex=str(meta["sex"]), foot=foot,
                          origin_lab=(float(meta["origin_lab"][0]), float(meta["origin_lab"][1])),
                          strategies=strategies, maps=maps, provenance=meta.get("provenance", {}))
