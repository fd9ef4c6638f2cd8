# com_estimator: MarkerSet (/sts/markers) -> ComState (/sts/com). Values are the defaults of
# sts_monitor/io/node_params.py (COM_PARAMS), written out so a lab can see and change them.
/**/com_estimator:     # any namespace
  ros__parameters:
    rate_hz: 480.0            # nominal marker frame rate [Hz]
    window_s: 0.25            # causal local polynomial (Savitzky-Golay) window [s]
    lag_s: 0.03               # evaluation point behind the newest frame: the stated lag (ComState.filter_lag) [s]
    order: 4                  # degree of the local polynomial. 4 / 0.25 s / 0.03 s: the low-lag estimator of
                              # issue 18 (bench/estimator_lag.py), judged with basins calibrated on its own
                              # states (fit --online; docs/exoskeleton_contract.md §9). The former default,
                              # the centred quadratic: order 2, window_s 0.24, lag_s 0.12
    max_gap_s: 0.1            # occlusions / frame gaps up to this are bridged; longer -> valid=false [s]
    restart_jump_s: 1.0       # a stamp this far off the stream clock is dropped; 5 in a row behind restart [s]
    sex: "M"                  # de Leva table; overridden by the profile's when `profile` is set
    segment_model: "holmes3"  # sts_monitor.core.body.whole_body_com model: holmes3 | penacabra5
    segment_table: "deleva"   # deleva | winter
    profile: ""               # subject profile (.npz); its sex selects the table
    frame_id: "world"         # expected lab frame ('' accepts any)
    input_reliability: "best_effort"   # sensor data QoS in; "reliable" for lossless recording/tests
    input_depth: 10
    output_reliability: "reliable"
    output_depth: 50
    diagnostics_period: 0.25  # /diagnostics period [s] (from a thread of its own)
