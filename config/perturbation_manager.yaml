# Parameters of sts_monitor's perturbation_manager node (and the simulated rig driver).
# python -m sts_monitor.ros.perturbation_manager_node --ros-args --params-file config/perturbation_manager.yaml
# Interlock limits are read-only at run time: change them here and restart.
/**/perturbation_manager:   # any namespace
  ros__parameters:
    protocol_file: config/perturbation_protocol.yaml
    log_dir: perturbation_log            # resumed on restart; refused if written for another protocol
    max_attempts: 3                      # a refused / missed / aborted trigger is retried up to this
    # --- interlocks (sts_monitor.core.rig.interlocks) ---
    max_peak_force_fraction: 0.40        # cap on the peak cable force: 40 % of body weight
    max_peak_force: 400.0                # and an absolute cap [N]; the lower one binds
    max_baseline_force: 40.0             # largest pretension [N] (Appendix A uses 19.6 N)
    max_pulse_duration: 0.5              # [s] (Appendix A: 0.25 s)
    min_pull_interval: 3.0               # [s] between two pulls
    max_pulls_per_window: 12             # pulls ...
    rate_window: 120.0                   # ... per this many seconds
    data_deadline: 0.1                   # a trigger needs a balance state younger than this [s]
    stale_disarm_after: 0.5              # disarm when no balance state for this long [s]
    trigger_window_min: 0.05             # pulls only between these %STS (0..1)
    trigger_window_max: 0.95
    max_trigger_lateness: 0.10           # refuse when the online %STS overshot the target by more
    # --- sequencing ---
    rest_between_trials_s: 1.0
    cue_timeout_s: 20.0
    settle_after_standing_s: 4.0         # no TRIAL_END this long after STANDING: call it a success (a later STEP/SIT still counts until then)
    trial_timeout_s: 15.0
    monitor_strategy_service: balance_monitor/set_strategy   # 'none' = do not switch the monitor (relative: same namespace)
    exit_when_complete: false
    autostart: true                      # configure + activate at start (false: an operator or launch file does)
    # --- rig link and in-band checks (docs/safety.md) ---
    heartbeat_period_s: 0.02             # arming heartbeat to the rig; the rig stops a pulse 45 ms after the last beat
    report_timeout_s: 0.5                # no pulse report this long after the pulse should have ended: unconfirmed, disarm
    arm_confirm_max_s: 5.0               # arming takes two ~/arm requests, 0.2 .. 5 s apart
    max_stamp_age_s: 2.0                 # a balance state stamped older / further ahead is suspect (disarm)
    max_stamp_future_s: 0.05

/**/rig_driver_sim:   # any namespace
  ros__parameters:
    rate_hz: 250.0
    max_force: 400.0                     # the rig's own limit on the peak tension [N]
    max_net_force: 400.0                 # and on the net force on the subject (peak - pretension) [N]
    max_baseline_force: 40.0             # pretension accepted [N]; never negative
    max_pulse_duration: 0.5
    min_pulse_interval: 2.0              # [s] between two pulse starts
    max_pulses_per_window: 20            # pulses ...
    rate_window: 120.0                   # ... per this many seconds
    heartbeat_timeout: 0.045             # stop a pulse this long after the manager's last heartbeat [s]
    min_heartbeats: 3                    # consecutive armed beats before a pulse is accepted
    max_command_age: 0.25                # refuse commands stamped further from the rig's clock [s]
    estop_release_hold: 0.5              # the local reset (SIGUSR1) needs this long without an e-stop 'true' [s]
    frame_id: world
