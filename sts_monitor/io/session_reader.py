"""Read a recorded session's bags into per-trial arrays (markers, CoM, cable force, events).

A session is one or more rosbag2 bags (folders with ``metadata.yaml``). Trials are the windows
between a ``TRIAL_START`` and the next ``TRIAL_END`` on ``/sts/trial_events``; every other topic
is cut into those windows. Positions are converted from REP-103 lab coordinates (x anterior,
z up) to the core's pair (x anterior, y up) here and only here (DESIGN.md §3).

Problems do not stop the session: a bag that cannot be split into trials, a trial with a missing
topic or undecodable labels is recorded in :attr:`Session.skipped` / :attr:`RawTrial.issues` with
a message naming the bag, trial and topic.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterable

import numpy as np
from numpy.typing import NDArray

from sts_monitor.errors import StsMonitorError
from sts_monitor.io.bags import BagError, BagReader, ns_from_time
from sts_monitor.io.labels import LabelError, TrialLabels, labels_from_detail
from sts_monitor.core.vocabulary import EventKind, Topic, name_of

FloatArray = NDArray[np.float64]




class SessionError(StsMonitorError):
    """A session cannot be read at all (no bags, no trial events anywhere)."""


@dataclass
class TrialEventRecord:
    """One TrialEvent: kind name, time [s since the trial start], percent_sts, detail text."""

    kind: str
    t: float
    percent_sts: float
    detail: str


@dataclass
class RawTrial:
    """One trial's recordings; times are seconds since the trial's TRIAL_START.

    Attributes
    ----------
    marker_t : (N,) array
    markers : dict
        Marker name → (N, 2) ``[x, y]`` (lab x anterior, lab z up) [m].
    visible : dict
        Marker name → (N,) bool.
    com_t, com_pos, com_vel : arrays
        ``/sts/com`` samples (``(M,)``, ``(M, 2)``, ``(M, 2)``); empty when the topic is absent.
    cable_t, cable_fx : arrays
        ``/sts/cable_force`` samples (anterior force, N).
    """

    trial_id: str
    bag: str
    start_ns: int
    end_ns: int
    detail: dict[str, Any] = field(default_factory=dict)
    labels: TrialLabels | None = None
    marker_t: FloatArray = field(default_factory=lambda: np.zeros(0))
    markers: dict[str, FloatArray] = field(default_factory=dict)
    visible: dict[str, NDArray[np.bool_]] = field(default_factory=dict)
    com_t: FloatArray = field(default_factory=lambda: np.zeros(0))
    com_pos: FloatArray = field(default_factory=lambda: np.zeros((0, 2)))
    com_vel: FloatArray = field(default_factory=lambda: np.zeros((0, 2)))
    cable_t: FloatArray = field(default_factory=lambda: np.zeros(0))
    cable_fx: FloatArray = field(default_factory=lambda: np.zeros(0))
    events: list[TrialEventRecord] = field(default_factory=list)
    subject: str = ""
    issues: list[str] = field(default_factory=list)

    def event_time(self, kind: str) -> float | None:
        """Time [s] of the first event of ``kind`` (None if absent)."""
        for e in self.events:
            if e.kind == kind:
                return e.t
        return None


@dataclass
class Session:
    """Trials read from a set of bags, and what could not be read."""

    trials: list[RawTrial] = field(default_factory=list)
    skipped: list[str] = field(default_factory=list)
    bags: list[str] = field(default_factory=list)


def find_bags(paths: Iterable[Path | str]) -> list[Path]:
    """Bag folders among ``paths``: a folder with ``metadata.yaml`` is a bag, others are searched."""
    out: list[Path] = []
    for p in map(Path, paths):
        if not p.exists():
            raise SessionError(f"The path {p} does not exist")
        if (p / "metadata.yaml").is_file():
            out.append(p)
        elif p.is_dir():
            out.extend(sorted(m.parent for m in p.rglob("metadata.yaml")))
        else:
            raise SessionError(f"{p} is not a rosbag2 bag (a folder with metadata.yaml) or a folder of bags")
    return out


def _subject_of(trial_id: str, detail: dict[str, Any], msg_subject: str) -> str:
    for key in ("subject", "subject_id"):
        if detail.get(key):
            return str(detail[key])
    if msg_subject:
        return msg_subject
    return trial_id.split("_")[0]


def stamp_of(msg: Any, fallback_ns: int) -> int:
    """Header stamp of a message in ns (the bag time if it has no header)."""
    h = getattr(msg, "header", None)
    if h is None:
        return int(fallback_ns)
    return ns_from_time(h.stamp)


def _align(off: int, n: int) -> int:
    """CDR alignment relative to the end of the 4-byte encapsulation header."""
    return 4 + ((off - 4 + n - 1) // n) * n


def _string_end(buf: bytes, off: int) -> int:
    off = _align(off, 4)
    n = int.from_bytes(buf[off:off + 4], "little")
    return off + 4 + n


def _layout(msgtype: str, buf: bytes) -> dict[str, Any]:
    """Byte offsets of the fields we read, from one CDR-LE message (later messages with the same
    bytes between the stamp and the data share them)."""
    off = _string_end(buf, 12)  # header.frame_id
    if msgtype.endswith("MarkerSet"):
        off = _string_end(buf, off)  # subject
        off = _align(off, 4)
        count = int.from_bytes(buf[off:off + 4], "little")
        off += 4
        names = []
        for _ in range(count):
            o = _align(off, 4)
            n = int.from_bytes(buf[o:o + 4], "little")
            names.append(buf[o + 4:o + 4 + n - 1].decode())
            off = o + 4 + n
        off = _align(off, 4)
        npos = int.from_bytes(buf[off:off + 4], "little")
        pos = _align(off + 4, 8)
        vis = _align(pos + 24 * npos, 4)
        nvis = int.from_bytes(buf[vis:vis + 4], "little")
        return {"prefix": pos, "names": names, "pos": pos, "npos": npos, "vis": vis + 4, "nvis": nvis}
    if msgtype.endswith("ComState"):
        pos = _align(off, 8)
        return {"prefix": off, "pos": pos, "valid": pos + 72}
    if msgtype.endswith("WrenchStamped"):
        return {"prefix": off, "force": _align(off, 8)}
    raise ValueError(msgtype)


def _stamps(rows: NDArray[np.uint8]) -> NDArray[np.int64]:
    sec = rows[:, 4:8].copy().view("<i4")[:, 0].astype(np.int64)
    nsec = rows[:, 8:12].copy().view("<u4")[:, 0].astype(np.int64)
    return sec * 1_000_000_000 + nsec


def _doubles(rows: NDArray[np.uint8], off: int, n: int) -> FloatArray:
    return rows[:, off:off + 8 * n].copy().view("<f8")


def _decode_fast(msgtype: str, raw: list[bytes]) -> dict[str, Any] | None:
    """Vectorised decoding of same-layout CDR-LE messages; None if the layout varies."""
    if not raw:
        return None
    L = len(raw[0])
    if raw[0][:2] != b"\x00\x01" or any(len(r) != L for r in raw):
        return None
    rows = np.frombuffer(b"".join(raw), dtype=np.uint8).reshape(len(raw), L)
    lay = _layout(msgtype, raw[0])
    # everything between the stamp and the data must be identical (frame_id, subject, names)
    pre = rows[:, 12:lay["prefix"]]
    if pre.size and not np.all(pre == pre[0]):
        return None
    out: dict[str, Any] = {"stamp": _stamps(rows)}
    if msgtype.endswith("MarkerSet"):
        n = lay["npos"]
        if len(lay["names"]) != n:
            return None
        out["names"] = lay["names"]
        out["pos"] = _doubles(rows, lay["pos"], 3 * n).reshape(len(raw), n, 3)
        if lay["nvis"] == n:
            out["vis"] = rows[:, lay["vis"]:lay["vis"] + n].astype(bool)
        else:
            out["vis"] = np.ones((len(raw), n), dtype=bool)
    elif msgtype.endswith("ComState"):
        d = _doubles(rows, lay["pos"], 9)
        out["pos"], out["vel"] = d[:, 0:3], d[:, 3:6]
        out["valid"] = rows[:, lay["valid"]].astype(bool)
    else:
        out["force"] = _doubles(rows, lay["force"], 3)
    return out


def _decode_slow(msgtype: str, raw: list[bytes]) -> dict[str, Any]:
    from sts_monitor.io.bags import get_typestore

    store = get_typestore()
    # rosbags builds the message classes at run time: they have no static type to name here
    msgs: list[Any] = [store.deserialize_cdr(r, msgtype) for r in raw]
    out: dict[str, Any] = {"stamp": np.array([ns_from_time(m.header.stamp) for m in msgs], dtype=np.int64)}
    if msgtype.endswith("MarkerSet"):
        names = sorted({n for m in msgs for n in m.names})
        pos = np.full((len(msgs), len(names), 3), np.nan)
        vis = np.zeros((len(msgs), len(names)), dtype=bool)
        for i, m in enumerate(msgs):
            for j, nm in enumerate(m.names):
                k = names.index(nm)
                p = m.positions[j]
                pos[i, k] = (p.x, p.y, p.z)
                vis[i, k] = bool(m.visible[j]) if len(m.visible) == len(m.names) else True
        out.update(names=names, pos=pos, vis=vis)
    elif msgtype.endswith("ComState"):
        out["pos"] = np.array([[m.position.x, m.position.y, m.position.z] for m in msgs]).reshape(-1, 3)
        out["vel"] = np.array([[m.velocity.x, m.velocity.y, m.velocity.z] for m in msgs]).reshape(-1, 3)
        out["valid"] = np.array([m.valid for m in msgs], dtype=bool)
    else:
        out["force"] = np.array([[m.wrench.force.x, m.wrench.force.y, m.wrench.force.z]
                                 for m in msgs]).reshape(-1, 3)
    return out


def _decode_grouped(msgtype: str, raw: list[bytes]) -> dict[str, Any] | None:
    """:func:`_decode_fast` on groups of same-layout messages (a session bag holds several
    subjects, whose subject strings differ), merged back in the original message order.
    None if some group cannot be decoded fast."""
    if not raw:
        return None
    lengths = np.fromiter((len(r) for r in raw), dtype=np.int64, count=len(raw))
    parts: list[tuple[NDArray[np.intp], dict[str, Any]]] = []
    for L in np.unique(lengths):
        ids = np.flatnonzero(lengths == L)
        while ids.size:
            first = raw[ids[0]]
            if first[:2] != b"\x00\x01" or L < 12:
                return None
            lay = _layout(msgtype, first)
            head = np.frombuffer(b"".join(raw[i][12:lay["prefix"]] for i in ids), dtype=np.uint8)
            head = head.reshape(ids.size, -1)
            same = np.all(head == head[0], axis=1) if head.shape[1] else np.ones(ids.size, dtype=bool)
            part = _decode_fast(msgtype, [raw[i] for i in ids[same]])
            if part is None:
                return None
            parts.append((ids[same], part))
            ids = ids[~same]
        if len(parts) > 1000:
            return None  # no common layouts: not worth it
    n = len(raw)
    out: dict[str, Any] = {"stamp": np.empty(n, dtype=np.int64)}
    if msgtype.endswith("MarkerSet"):
        lists = [p["names"] for _, p in parts]
        names = list(lists[0]) if all(nm == lists[0] for nm in lists) else sorted({x for nm in lists for x in nm})
        out.update(names=names, pos=np.full((n, len(names), 3), np.nan), vis=np.zeros((n, len(names)), dtype=bool))
    for ids, p in parts:
        out["stamp"][ids] = p["stamp"]
        if msgtype.endswith("MarkerSet"):
            cols = [out["names"].index(x) for x in p["names"]]
            out["pos"][np.ix_(ids, cols)] = p["pos"]
            out["vis"][np.ix_(ids, cols)] = p["vis"]
        else:
            for k, v in p.items():
                if k == "stamp":
                    continue
                if k not in out:
                    out[k] = np.empty((n,) + v.shape[1:], dtype=v.dtype)
                out[k][ids] = v
    return out


def _decode(msgtype: str, raw: list[bytes]) -> dict[str, Any]:
    try:
        fast = _decode_fast(msgtype, raw)
        if fast is None:
            fast = _decode_grouped(msgtype, raw)
    except (ValueError, IndexError):
        fast = None
    out = fast if fast is not None else _decode_slow(msgtype, raw)
    order = np.argsort(out["stamp"], kind="stable")
    if np.any(np.diff(order) != 1):
        out = {k: (v[order] if isinstance(v, np.ndarray) else v) for k, v in out.items()}
    return out


def read_bag(path: Path | str, topics: tuple[str, ...] = (Topic.MARKERS, Topic.COM, Topic.CABLE_FORCE)
             ) -> tuple[list[RawTrial], list[str]]:
    """Read one bag into trials (one pass over the bag); returns ``(trials, problems)``.

    A bag without ``/sts/trial_events`` (or without any TRIAL_START) yields no trials and one
    problem naming the bag and topic. A trial whose markers are missing gets an issue naming the
    topic. ``topics`` lists the streams to cut into trials (leave out ``/sts/com`` to read faster).
    """
    from sts_monitor.io.bags import get_typestore

    path = Path(path)
    problems: list[str] = []
    try:
        reader_cm = BagReader(path)
        reader = reader_cm.__enter__()
    except BagError as exc:
        return [], [str(exc)]
    try:
        have = reader.topics
        if Topic.TRIAL_EVENTS not in have:
            return [], [f"bag {path}: topic {Topic.TRIAL_EVENTS} is missing, so its trials cannot be found; bag skipped"]
        wanted = [tp for tp in topics if tp in have]
        raw: dict[str, list[bytes]] = {tp: [] for tp in wanted}
        events: list[tuple[int, Any]] = []
        store = get_typestore()
        try:
            for topic, msgtype, st, data in reader.messages([Topic.TRIAL_EVENTS, *wanted], raw=True):
                if topic == Topic.TRIAL_EVENTS:
                    msg = store.deserialize_cdr(data, msgtype)
                    events.append((stamp_of(msg, st), msg))
                else:
                    raw[topic].append(data)
        except BagError as exc:
            return [], [f"bag {path}: {exc}; bag skipped"]
        streams = {tp: _decode(have[tp], raw[tp]) for tp in wanted if raw[tp]}
        raw.clear()
    finally:
        reader_cm.__exit__(None, None, None)
    events.sort(key=lambda e: e[0])
    trials: list[RawTrial] = []
    open_trial: RawTrial | None = None
    for st, ev in events:
        kind = name_of(EventKind, ev.kind)
        if kind == "TRIAL_START":
            if open_trial is not None:
                problems.append(f"bag {path}: trial {open_trial.trial_id} has no TRIAL_END before the next "
                                "TRIAL_START; it ends there")
                open_trial.end_ns = st
                trials.append(open_trial)
            try:
                detail = json.loads(ev.detail) if ev.detail.strip() else {}
                if not isinstance(detail, dict):
                    raise ValueError("not an object")
            except ValueError as exc:
                problems.append(f"bag {path}: trial {ev.trial_id}: TRIAL_START detail is not a JSON object ({exc})")
                detail = {}
            open_trial = RawTrial(trial_id=ev.trial_id, bag=str(path), start_ns=st, end_ns=-1, detail=detail)
            continue
        if open_trial is None or ev.trial_id != open_trial.trial_id:
            continue
        if kind == "TRIAL_END":
            open_trial.end_ns = st
            trials.append(open_trial)
            open_trial = None
            continue
        open_trial.events.append(TrialEventRecord(kind, (st - open_trial.start_ns) * 1e-9,
                                                  float(ev.percent_sts), ev.detail))
    if open_trial is not None:
        problems.append(f"bag {path}: trial {open_trial.trial_id} has no TRIAL_END; it runs to the end of the bag")
        open_trial.end_ns = np.iinfo(np.int64).max
        trials.append(open_trial)
    if not trials:
        return [], [f"bag {path}: no TRIAL_START events on {Topic.TRIAL_EVENTS}; bag skipped"]
    for tr in trials:
        tr.events.sort(key=lambda e: e.t)
        try:
            tr.labels = labels_from_detail(tr.trial_id, tr.detail, f"bag {path}, trial {tr.trial_id}")
        except LabelError as exc:
            tr.issues.append(str(exc))
        if tr.labels is not None and tr.labels.subject:
            tr.subject = tr.labels.subject
    _cut_streams(path, trials, have, streams)
    return trials, problems


def _cut_streams(path: Path, trials: list[RawTrial], have: dict[str, str],
                 streams: dict[str, dict[str, Any]]) -> None:
    for tr in trials:
        t0, t1 = tr.start_ns, tr.end_ns

        def window(d: dict[str, Any], t0: int = t0, t1: int = t1) -> slice:
            st = d["stamp"]
            return slice(int(np.searchsorted(st, t0, side="left")), int(np.searchsorted(st, t1, side="right")))

        mk = streams.get(Topic.MARKERS)
        if mk is not None:
            w = window(mk)
            if w.stop > w.start:
                tr.marker_t = (mk["stamp"][w] - t0) * 1e-9
                for j, name in enumerate(mk["names"]):
                    p = mk["pos"][w, j]
                    tr.markers[name] = np.stack([p[:, 0], p[:, 2]], axis=1)
                    tr.visible[name] = mk["vis"][w, j] & np.all(np.isfinite(p), axis=1)
            else:
                tr.issues.append(f"bag {path}: no {Topic.MARKERS} messages inside trial {tr.trial_id}")
        else:
            tr.issues.append(f"bag {path}: topic {Topic.MARKERS} is missing (trial {tr.trial_id})")
        cm = streams.get(Topic.COM)
        if cm is not None:
            w = window(cm)
            tr.com_t = (cm["stamp"][w] - t0) * 1e-9
            ok = cm["valid"][w]
            tr.com_pos = np.where(ok[:, None], cm["pos"][w][:, [0, 2]], np.nan)
            tr.com_vel = np.where(ok[:, None], cm["vel"][w][:, [0, 2]], np.nan)
        cb = streams.get(Topic.CABLE_FORCE)
        if cb is not None:
            w = window(cb)
            tr.cable_t = (cb["stamp"][w] - t0) * 1e-9
            tr.cable_fx = cb["force"][w][:, 0]
        elif tr.labels is not None and tr.labels.is_pull:
            tr.issues.append(f"bag {path}: topic {Topic.CABLE_FORCE} is missing (trial {tr.trial_id}); the pull onset "
                             "comes from its PERTURBATION_ONSET event")
        if not tr.subject:
            tr.subject = _subject_of(tr.trial_id, tr.detail, "")


def _read_one(args: tuple[str, tuple[str, ...]]) -> tuple[list[RawTrial], list[str]]:
    return read_bag(args[0], args[1])


def read_session(paths: Iterable[Path | str], workers: int = 1, progress: bool = False,
                 topics: tuple[str, ...] = (Topic.MARKERS, Topic.COM, Topic.CABLE_FORCE)) -> Session:
    """Read every bag under ``paths`` (in ``workers`` processes), keeping problems as messages."""
    import sys

    bags = find_bags(paths)
    if not bags:
        raise SessionError(f"no rosbag2 bags found under {', '.join(map(str, paths))}")
    session = Session(bags=[str(b) for b in bags])
    results: list[tuple[list[RawTrial], list[str]]] = []
    if workers > 1 and len(bags) > 1:
        from concurrent.futures import ProcessPoolExecutor

        with ProcessPoolExecutor(max_workers=workers) as ex:
            for n, res in enumerate(ex.map(_read_one, [(str(b), topics) for b in bags]), start=1):
                results.append(res)
                if progress:
                    print(f"\rreading bags {n}/{len(bags)}", end="", file=sys.stderr, flush=True)
    else:
        for n, b in enumerate(bags, start=1):
            results.append(read_bag(b, topics))
            if progress:
                print(f"\rreading bags {n}/{len(bags)}", end="", file=sys.stderr, flush=True)
    if progress:
        print("", file=sys.stderr)
    for trials, problems in results:
        session.trials.extend(trials)
        session.skipped.extend(problems)
    return session


def trial_input(raw: RawTrial, labels: TrialLabels | None = None,
                foot_origin: tuple[float, float] | None = None) -> Any:
    """The core's :class:`~sts_monitor.core.calibration.pipeline.TrialInput` of a raw trial.

    ``labels`` (e.g. from a sidecar CSV) override the ones in the bag's TRIAL_START detail.
    ``foot_origin`` (lab x, z of the ball of the foot), if given, overrides the TRIAL_START
    ``foot.mtp_x_m``; either is the basin origin of a trial without a toe marker.

    Raises
    ------
    LabelError
        If the trial has no usable labels at all.
    """
    from sts_monitor.core.calibration.pipeline import TrialInput

    lab = labels or raw.labels
    if lab is None:
        why = "; ".join(raw.issues) or "no TRIAL_START detail"
        raise LabelError(f"bag {raw.bag}, trial {raw.trial_id}: no usable labels ({why}); give them in a "
                         "sidecar CSV (--labels)")
    pert = raw.event_time("PERTURBATION_ONSET")
    truth: dict[str, float] = {}
    d = raw.detail
    for key, names in (("start", ("true_start_s", "true_start", "start_s", "onset_s")),
                       ("T", ("true_T_s", "true_T", "T_s", "duration_s", "true_duration_s"))):
        for n in names:
            if isinstance(d.get(n), (int, float)):
                truth[key] = float(d[n])
                break
    for kind, key in (("ONSET", "onset_event"), ("STANDING", "standing_event"), ("STEP", "step"), ("SIT", "sit"),
                      ("SEAT_OFF", "seat_off")):
        tv = raw.event_time(kind)
        if tv is not None:
            truth[key] = tv
    origin, source, foot = foot_from_detail(d)
    if foot_origin is not None:
        origin, source = (float(foot_origin[0]), float(foot_origin[1])), "--foot-origin"
    return TrialInput(trial_id=raw.trial_id, subject=lab.subject or raw.subject, strategy=lab.strategy,
                      condition=lab.condition, outcome=lab.outcome, force_level=lab.force_level,
                      direction=lab.direction, marker_t=raw.marker_t, markers=raw.markers, visible=raw.visible,
                      com_t=raw.com_t, com_pos=raw.com_pos, cable_t=raw.cable_t, cable_fx=raw.cable_fx,
                      pert_event_t=pert, truth=truth, foot_origin=origin, foot_origin_source=source,
                      foot_labels=foot)


def foot_from_detail(detail: dict[str, Any]) -> tuple[tuple[float, float] | None, str, dict[str, float]]:
    """Ball of the foot (lab x, z) and foot landmarks from a TRIAL_START detail's ``foot`` object.

    ``foot.mtp_x_m`` gives x; the height is ``foot.mtp_z_m`` when present, else 0 (the floor; a
    toe marker sits a few cm higher, so a CoM-only fit's r_y differs from a marker fit's by that).
    Returns ``(origin or None, source text, {heel_x, ankle_x, ankle_height} present)``.
    """
    f = detail.get("foot") if isinstance(detail, dict) else None
    if not isinstance(f, dict) or not isinstance(f.get("mtp_x_m"), (int, float)):
        return None, "", {}
    z = float(f["mtp_z_m"]) if isinstance(f.get("mtp_z_m"), (int, float)) else 0.0
    landmarks = {}
    for key, name in (("heel_x", "heel_x_m"), ("ankle_x", "ankle_x_m"), ("ankle_height", "ankle_height_m")):
        if isinstance(f.get(name), (int, float)):
            landmarks[key] = float(f[name])
    return (float(f["mtp_x_m"]), z), "TRIAL_START foot.mtp_x_m" + (", mtp_z_m" if "mtp_z_m" in f else
                                                                    " (height 0 = floor)"), landmarks


def subject_parameters(trials: list[RawTrial]) -> dict[str, dict[str, Any]]:
    """Subject → ``{mass_kg, height_m, sex}`` from TRIAL_START details (first trial that has them)."""
    out: dict[str, dict[str, Any]] = {}
    keys = {"mass_kg": ("mass_kg", "mass", "body_mass_kg"), "height_m": ("height_m", "height", "stature_m"),
            "sex": ("sex", "gender")}
    for tr in trials:
        d = tr.detail
        sub = out.setdefault(tr.subject, {})
        for k, names in keys.items():
            if k in sub:
                continue
            for n in names:
                if d.get(n) not in (None, ""):
                    sub[k] = d[n]
                    break
            subj = d.get("subject_params") or d.get("body")
            if k not in sub and isinstance(subj, dict):
                for n in names:
                    if subj.get(n) not in (None, ""):
                        sub[k] = subj[n]
                        break
    return out
