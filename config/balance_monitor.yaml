# balance_monitor: ComState (+ cable force, seat force, toe marker) -> BalanceState / RiskAlert /
# TrialEvent. Values are the defaults of sts_monitor/io/node_params.py (BALANCE_PARAMS); `sts-monitor
# replay --params` reads this same file, so a replay is configured exactly like the live node.
/**/balance_monitor:   # any namespace (a bare "balance_monitor:" would not apply under namespace:=rig1)
  ros__parameters:
    profile: ""               # subject profile (.npz from `sts-monitor fit`); '' = UNKNOWN until LoadProfile
    strategy: "N"             # N | MT | QS
    controller: "inputbounds" # basin: inputbounds | fffb | lqr | naive
    map_model: "simple"       # map that sets map_stable: simple | inertia_variable
    frame_id: "world"         # expected lab frame ('' accepts any)
    side_delay_s: 0.02        # cable/seat/toe samples take effect this long after their stamps [s]
    perturbation_threshold: 10.0  # cable force above its running baseline that marks a pull [N]
    max_invalid_s: 0.5        # longer invalid runs abandon the trial [s]
    restart_jump_s: 1.0       # a stamp this far off the stream clock is dropped; 5 in a row behind restart [s]
    online_calibration: true  # judge with the profile's per-set basin dilation (fit --online) when it has one;
                              # a profile without it is judged with the plain basins (said on /diagnostics)
    dilation_scale: 1.0       # share a of that dilation used (set k: 1 + a (d_k - 1)) until a pull is seen
    dilation_scale_after_pull: 0.0  # ... and once a pull was seen in the rise (bench/online_levers.py)
    origin_from_toe: true     # basin origin x = this trial's seated toe marker (Holmes 2020 §2.2.1)
    segmentation:
      lag: 0.12               # onset, T_hat and events run on a copy of /sts/com smoothed to this total
                              # lag (acceleration thresholds); the basin judges the newest state [s]
      match_signal: "auto"    # T_hat matching: auto (v_x; QS v_y) | acc_x (Appendix B) | vel_x | vel_y
      align_at_peak: true     # re-align at the matched signal's peak once it has passed
      min_prefix_s: 0.15      # T_hat = T_nom until the prefix after onset is this long [s]
      onset_s: 0.025          # a_x above 20 % of the nominal peak for this long = onset [s]
      seat_off_force: 20.0    # seat force below this = seat-off [N] (kinematic rule without a seat plate)
      sit_velocity: 0.02      # sit: v_x and v_y both below -this [m/s] ...
      sit_s: 0.025            # ... for this long [s]
      sit_drop: 0.03          # ... with the CoM this far below its highest point since onset [m]
      sit_return_fraction: 0.6  # once STANDING only a fall back after a pull is a sit: the CoM back this
                              # share of the way from its highest point to the seated height ...
      sit_after_pull: 1.5     # ... within this long after the trial's pull [s]
      sit_down_rest: 0.05     # once STANDING, back on the seat and no longer descending this long
                              # ends the trial (sitting down is no failure) [s]
      rearm_rest: 0.5         # after a step or sit: seated and still this long ends the trial [s]
      onset_min_velocity: 0.01  # onset also needs v_x risen to this over the onset run [m/s]
    risk:
      caution_margin: 0.15    # CAUTION when 1 - beta < this
      hysteresis: 0.05        # a milder level needs the margin to clear its threshold by this
      enter_s: 0.03           # a more severe level once asked for this long (DANGER: 30 ms outside) [s]
      exit_s: 0.05            # a milder level once clear this long (24 samples at 480 Hz) [s]
      map_caution: true       # an unstable Pai-Patton state raises CAUTION
    trial_start_topic: "sts/perturbation/cue"  # TRIAL_STARTs here name the trials on every output ('' = none);
                                               # relative: in the node's namespace
    use_markers_for_step: true
    input_reliability: "best_effort"  # sensor data QoS in; "reliable" for lossless recording/tests
    input_depth: 10
    state_reliability: "best_effort"  # BalanceState: best effort, keep last
    state_depth: 10
    diagnostics_period: 0.25  # [s], from a thread of its own: never silent for longer than this plus scheduling
    autostart: true           # configure (load the profile) and activate (judge) at start; false: a managed
                              # node waiting for `ros2 lifecycle set /balance_monitor configure` / `activate`
