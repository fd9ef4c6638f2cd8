"""Parameter tables of com_estimator and balance_monitor, shared by the nodes and by replay.

The nodes declare every entry (with its description and range) and build their core objects with
:func:`monitor_config` / :func:`com_estimator`; ``sts-monitor replay`` reads the same YAML files
(``config/*.yaml``, the ``ros__parameters`` of the node) through :func:`read_params_file`, so live
and replay are configured identically. No rclpy import here.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from sts_monitor.core.live.monitor import MonitorConfig
from sts_monitor.core.body.online_com import OnlineComEstimator, SegmentModel
from sts_monitor.core.segmentation.online import SegmenterParams
from sts_monitor.core.live.risk import RiskParams
from sts_monitor.errors import StsMonitorError
from sts_monitor.core.vocabulary import Topic, relative


class ParamsError(StsMonitorError):
    """A parameter file cannot be read or holds an unknown or ill-typed parameter."""


_S, _R = SegmenterParams(), RiskParams()

#: Strategy names a parameter file may use besides the codes N, MT and QS. A bare ``N`` in a YAML
#: file written by launch_ros (``yaml.dump``) reaches rcl unquoted, and rcl reads it as the boolean
#: false; these names cannot be mistaken for anything but strings.
STRATEGY_NAMES: dict[str, str] = {"natural": "N", "momentum_transfer": "MT", "quasi_static": "QS"}
STRATEGY_CODES = ("N", "MT", "QS")


def strategy_code(value: str) -> str:
    """The code (N | MT | QS) of a strategy given by code or by name (``natural``, ``momentum_transfer``,
    ``quasi_static``; case and ``-``/space instead of ``_`` do not matter).

    Raises
    ------
    ParamsError
        For anything else, naming the accepted spellings.
    """
    text = str(value).strip()
    if text.upper() in STRATEGY_CODES:
        return text.upper()
    code = STRATEGY_NAMES.get(text.lower().replace("-", "_").replace(" ", "_"))
    if code is None:
        raise ParamsError(f"unknown strategy {value!r}; use one of {', '.join(STRATEGY_CODES)} or "
                          f"{', '.join(STRATEGY_NAMES)}")
    return code


def strategy_name(code: str) -> str:
    """The name of a strategy code, the spelling YAML keeps a string (``N`` -> ``natural``)."""
    return {v: k for k, v in STRATEGY_NAMES.items()}[strategy_code(code)]


#: Parameters that were sample counts (their meaning changed with the frame rate) or rules that are
#: gone, and what replaced them (issue 18).
RENAMED: dict[str, str] = {
    "segmentation.onset_samples": "segmentation.onset_s (seconds)",
    "segmentation.sit_samples": "segmentation.sit_s (seconds)",
    "risk.enter_samples": "risk.enter_s (seconds)",
    "risk.exit_samples": "risk.exit_s (seconds)",
    "segmentation.sit_standing_window": "segmentation.sit_after_pull (seconds after the trial's pull; without a "
                                        "pull no descent after STANDING is a sit)",
}

#: name -> (default, description, lo, hi)
BALANCE_PARAMS: dict[str, tuple[Any, str, float | None, float | None]] = {
    "profile": ("", "subject profile (.npz from `sts-monitor fit`); '' = none", None, None),
    "strategy": ("N", "strategy whose basin is checked: N | MT | QS, or natural | momentum_transfer | quasi_static",
                 None, None),
    "controller": ("inputbounds", "basin controller: inputbounds | fffb | lqr | naive", None, None),
    "map_model": ("simple", "map whose flag sets map_stable: simple | inertia_variable", None, None),
    "frame_id": ("world", "expected lab frame of the inputs ('' accepts any)", None, None),
    "side_delay_s": (0.02, "cable/seat/toe samples take effect this long after their stamps (determinism) [s]", 0.0, 1.0),
    "perturbation_threshold": (10.0, "cable force above its baseline that marks a pull [N]", 0.1, 1000.0),
    "max_invalid_s": (0.5, "a longer run of invalid data abandons the trial [s]", 0.01, 60.0),
    "restart_jump_s": (1.0, "a stamp this far from the stream clock is dropped; 5 in a row behind it restart the stream [s]", 0.0, 1e6),
    "segmentation.match_signal": ("auto", "T_hat template matching on: auto (v_x; QS v_y) | acc_x | vel_x | vel_y",
                                  None, None),
    "online_calibration": (True, "judge with the profile's online calibration (per-set basin dilation from the "
                           "calibration replay, fit --online) when it has one; else the plain basins (said in the "
                           "load message)", None, None),
    "dilation_scale": (1.0, "share a of the online dilation used (set k dilated by 1 + a (d_k - 1)) until a "
                       "pull is seen in the rise", 0.0, 10.0),
    "dilation_scale_after_pull": (0.0, "share of the online dilation used once a pull was seen in the rise",
                                  0.0, 10.0),
    "origin_from_toe": (True, "basin origin x = the trial's own seated toe marker (else the profile's)", None, None),
    "t_hat_range": (0.0, "judge with the least gauge over T_hat (1 - r), T_hat, T_hat (1 + r); 0 = one point "
                    "(bench/online_reach.py)", 0.0, 0.5),
    "segmentation.lag": (0.12, "the segmentation runs on a copy of the CoM stream smoothed to this total lag "
                         "(the judged state keeps the estimator's) [s]", 0.0, 1.0),
    "segmentation.align_at_peak": (_S.align_at_peak, "re-align the candidates at the matched signal's peak once "
                                   "it has passed (Appendix B step 3c)", None, None),
    "segmentation.min_prefix_s": (_S.min_prefix_s, "T_hat = T_nom until the prefix is this long [s]", 0.0, 5.0),
    "segmentation.onset_s": (_S.onset_s, "a_x must stay above the onset threshold this long [s]", 0.0, 1.0),
    "segmentation.seat_off_force": (_S.seat_off_force_n, "seat force below this is seat-off [N]", 0.0, 2000.0),
    "segmentation.sit_velocity": (_S.sit_velocity, "sit: v_x and v_y both below -this [m/s]", 0.0, 2.0),
    "segmentation.sit_s": (_S.sit_s, "sit: for this long [s]", 0.0, 1.0),
    "segmentation.sit_drop": (_S.sit_drop_m, "sit: with the CoM this far below its highest point [m]", 0.0, 1.0),
    "segmentation.sit_return_fraction": (_S.sit_return_fraction, "sit once standing (after a pull): the CoM back "
                                         "this share of the way from its highest point to the seated height",
                                         0.0, 1.0),
    "segmentation.sit_after_pull": (_S.sit_after_pull_s, "sit once standing: only this long after the trial's pull "
                                    "[s]", 0.0, 60.0),
    "segmentation.sit_down_rest": (_S.sit_down_rest_s, "after STANDING: back on the seat and no longer descending "
                                   "this long ends the trial (a success) [s]", 0.0, 10.0),
    "segmentation.rearm_rest": (_S.rearm_rest_s, "after a step or sit: seated and still this long ends the trial [s]",
                                0.0, 60.0),
    "segmentation.onset_min_velocity": (_S.onset_min_velocity, "onset: v_x must have risen to this over the "
                                        "onset run [m/s]", 0.0, 1.0),
    "risk.caution_margin": (_R.caution_margin, "CAUTION when the basin margin 1-beta is below this", 0.0, 1.0),
    "risk.hysteresis": (_R.hysteresis, "a milder level needs the margin to clear its threshold by this", 0.0, 1.0),
    "risk.enter_s": (0.03, "a more severe level is taken once asked for this long [s] (issue 18: 30 ms "
                     "outside before DANGER; the core's RiskParams keep 6.25 ms)", 0.0, 10.0),
    "risk.exit_s": (_R.exit_s, "a milder level is taken once clear this long [s]", 0.0, 60.0),
    "risk.map_caution": (_R.map_caution, "an unstable Pai-Patton map state raises CAUTION", None, None),
    "trial_start_topic": (relative(Topic.PERTURBATION_CUE), "TrialEvent topic whose TRIAL_STARTs name the trials (the lab's "
                          "ids on every output); '' for none", None, None),
    "use_markers_for_step": (True, "subscribe to /sts/markers for the toe marker (step detection)", None, None),
    "input_reliability": ("best_effort", "input QoS: best_effort (sensor data) | reliable", None, None),
    "input_depth": (10, "input keep-last depth", 1, 100000),
    "state_reliability": ("best_effort", "BalanceState QoS: best_effort | reliable", None, None),
    "state_depth": (10, "BalanceState keep-last depth", 1, 100000),
    "diagnostics_period": (0.25, "period of /diagnostics [s] (published from a thread of its own)", 0.05, 60.0),
    "autostart": (False, "configure and activate at start (else lifecycle transitions from an operator or a "
                  "launch file; the node ignores it in replay)", None, None),
}

COM_PARAMS: dict[str, tuple[Any, str, float | None, float | None]] = {
    "rate_hz": (480.0, "nominal marker frame rate [Hz]", 1.0, 5000.0),
    "window_s": (0.25, "window of the causal local polynomial (Savitzky-Golay) fit [s]", 0.005, 2.0),
    "lag_s": (0.03, "evaluation lag of the causal fit: the stated lag of ComState.filter_lag [s]", 0.0, 1.0),
    "order": (4, "degree of the causal local polynomial fit (4 / 0.25 s / 0.03 s: the low-lag estimator of issue "
                 "18; 2 / 0.24 s / 0.12 s: the centred quadratic of before)", 2, 6),
    "max_gap_s": (0.1, "longest occlusion or frame gap that is bridged [s]", 0.0, 5.0),
    "restart_jump_s": (1.0, "a stamp this far from the stream clock is dropped; 5 in a row behind it restart the filter [s]", 0.0, 1e6),
    "sex": ("M", "de Leva table of the subject: M | F (the profile's, when a profile is given)", None, None),
    "segment_model": ("holmes3", "CoM model of sts_monitor.core.body.whole_body_com: holmes3 | penacabra5", None, None),
    "segment_table": ("deleva", "anthropometric table: deleva | winter", None, None),
    "profile": ("", "subject profile (.npz); when set its sex is used", None, None),
    "frame_id": ("world", "expected lab frame of the markers ('' accepts any)", None, None),
    "input_reliability": ("best_effort", "markers QoS: best_effort (sensor data) | reliable", None, None),
    "input_depth": (10, "markers keep-last depth", 1, 100000),
    "output_reliability": ("reliable", "ComState QoS: reliable | best_effort", None, None),
    "output_depth": (50, "ComState keep-last depth", 1, 100000),
    "diagnostics_period": (0.25, "period of /diagnostics [s] (published from a thread of its own)", 0.05, 60.0),
}


def defaults(table: dict[str, tuple[Any, str, float | None, float | None]]) -> dict[str, Any]:
    """Default values of a parameter table."""
    return {k: v[0] for k, v in table.items()}


def _flatten(d: dict[str, Any], prefix: str = "") -> dict[str, Any]:
    out: dict[str, Any] = {}
    for k, v in d.items():
        if isinstance(v, dict):
            out.update(_flatten(v, f"{prefix}{k}."))
        else:
            out[f"{prefix}{k}"] = v
    return out


def read_params_file(path: Path | str, node: str, table: dict[str, tuple[Any, str, float | None, float | None]]
                     ) -> dict[str, Any]:
    """Parameters of ``node`` in a ROS 2 YAML parameter file, over the table's defaults.

    Sections ``/**``, ``/**/<node>`` (any namespace, as the shipped files write it) and ``<node>``
    (or ``/<node>``) are merged, in that order. Unknown names and values of the wrong type raise
    :class:`ParamsError` naming them.
    """
    import yaml

    path = Path(path)
    try:
        doc = yaml.safe_load(path.read_text()) or {}
    except (OSError, yaml.YAMLError) as exc:
        raise ParamsError(f"The parameter file {path} cannot be read: {exc}") from exc
    values = defaults(table)
    for section in ("/**", f"/**/{node}", node, f"/{node}"):
        sec = doc.get(section)
        if not isinstance(sec, dict):
            continue
        params = sec.get("ros__parameters", {})
        for k, v in _flatten(params).items():
            if k in RENAMED:
                raise ParamsError(f"{path}: parameter {k!r} of {node} was replaced by {RENAMED[k]!r}")
            if k not in table:
                raise ParamsError(f"{path}: unknown parameter {k!r} for {node}")
            want = type(table[k][0])
            if want is float and isinstance(v, int) and not isinstance(v, bool):
                v = float(v)
            if not isinstance(v, want) or (want is int and isinstance(v, bool)):
                raise ParamsError(f"{path}: parameter {k!r} of {node} must be {want.__name__}, got {v!r}")
            values[k] = v
    return values


def default_config_dir() -> Path:
    """The package's ``config/`` (:func:`sts_monitor.io.package_data.config_dir`: this checkout's, else
    ``share/sts_monitor/config`` of the install, found through the ament index or the install prefix)."""
    from sts_monitor.io.package_data import config_dir

    return config_dir()


def load_params(params: Path | str | None = None, com_params: Path | str | None = None
                ) -> tuple[dict[str, Any], dict[str, Any]]:
    """balance_monitor and com_estimator parameter values from their YAML files (default: :func:`default_config_dir`)."""
    cfg_dir = default_config_dir()
    return (read_params_file(params or cfg_dir / "balance_monitor.yaml", "balance_monitor", BALANCE_PARAMS),
            read_params_file(com_params or cfg_dir / "com_estimator.yaml", "com_estimator", COM_PARAMS))


def monitor_config(p: dict[str, Any]) -> MonitorConfig:
    """The :class:`MonitorConfig` of balance_monitor parameter values."""
    return MonitorConfig(
        controller=p["controller"], map_model=p["map_model"], frame_id=p["frame_id"],
        side_delay_s=float(p["side_delay_s"]), pert_threshold_n=float(p["perturbation_threshold"]),
        max_invalid_s=float(p["max_invalid_s"]), restart_jump_s=float(p["restart_jump_s"]),
        match_signal=str(p["segmentation.match_signal"]), segmentation_lag_s=float(p["segmentation.lag"]),
        online_calibration=bool(p["online_calibration"]), origin_from_toe=bool(p["origin_from_toe"]),
        dilation_scale=float(p["dilation_scale"]), dilation_scale_after_pull=float(p["dilation_scale_after_pull"]),
        t_hat_range=float(p["t_hat_range"]),
        segmenter=SegmenterParams(min_prefix_s=float(p["segmentation.min_prefix_s"]),
                                  onset_s=float(p["segmentation.onset_s"]),
                                  align_at_peak=bool(p["segmentation.align_at_peak"]),
                                  sit_drop_m=float(p["segmentation.sit_drop"]),
                                  seat_off_force_n=float(p["segmentation.seat_off_force"]),
                                  sit_velocity=float(p["segmentation.sit_velocity"]),
                                  sit_s=float(p["segmentation.sit_s"]),
                                  sit_down_rest_s=float(p["segmentation.sit_down_rest"]),
                                  sit_return_fraction=float(p["segmentation.sit_return_fraction"]),
                                  sit_after_pull_s=float(p["segmentation.sit_after_pull"]),
                                  rearm_rest_s=float(p["segmentation.rearm_rest"]),
                                  onset_min_velocity=float(p["segmentation.onset_min_velocity"])),
        risk=RiskParams(caution_margin=float(p["risk.caution_margin"]), hysteresis=float(p["risk.hysteresis"]),
                        enter_s=float(p["risk.enter_s"]), exit_s=float(p["risk.exit_s"]),
                        map_caution=bool(p["risk.map_caution"])))


def com_estimator(p: dict[str, Any], sex: str | None = None) -> OnlineComEstimator:
    """The :class:`OnlineComEstimator` of com_estimator parameter values (``sex`` overrides ``p['sex']``)."""
    model = SegmentModel.for_subject(sex or p["sex"], p["segment_model"], p["segment_table"])
    return OnlineComEstimator(model, float(p["rate_hz"]), float(p["window_s"]), float(p["lag_s"]),
                              float(p["max_gap_s"]), float(p["restart_jump_s"]), int(p["order"]))
