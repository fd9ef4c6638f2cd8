<?xml version="1.0" encoding="UTF-8"?>
<!--
  SROS2 access-control policy of sts_monitor (docs/safety.md, "SROS2 set-up"): one enclave per node.
  The rules that protect the subject:
    * only perturbation_manager publishes /sts/perturbation/command and /sts/rig/heartbeat;
    * only the operator (and the e-stop button driver) publishes /sts/estop;
    * only the operator may call /perturbation_manager/arm and the manager's and the monitor's
      lifecycle services;
    * only balance_monitor publishes /sts/balance_state, /sts/alert and /sts/trial_events;
    * only rig_driver publishes /sts/cable_force and /sts/rig/pulse_report.
  A topic or service not granted here is denied (DDS Security permissions deny by default).
  Every node also needs the ROS 2 housekeeping topics and its own parameter services; they are
  granted per node below (rosout, parameter_events, ~/*parameter* services, ~/get_type_description).
  Generate the permission files with: ros2 security create_permission KEYSTORE ENCLAVE this-file
  (see docs/safety.md).
-->
<policy version="0.2.0">
  <enclaves>
    <enclave path="/sts_monitor/perturbation_manager">
      <profiles>
        <profile ns="/" node="perturbation_manager">
          <topics publish="ALLOW">
            <topic>sts/perturbation/command</topic>
            <topic>sts/rig/heartbeat</topic>
            <topic>sts/perturbation/cue</topic>
            <topic>diagnostics</topic>
            <topic>rosout</topic>
            <topic>parameter_events</topic>
            <topic>perturbation_manager/transition_event</topic>
          </topics>
          <topics subscribe="ALLOW">
            <topic>sts/balance_state</topic>
            <topic>sts/trial_events</topic>
            <topic>sts/estop</topic>
            <topic>sts/rig/pulse_report</topic>
            <topic>parameter_events</topic>
          </topics>
          <services reply="ALLOW">
            <service>perturbation_manager/arm</service>
            <service>perturbation_manager/change_state</service>
            <service>perturbation_manager/get_state</service>
            <service>perturbation_manager/get_available_states</service>
            <service>perturbation_manager/get_available_transitions</service>
            <service>perturbation_manager/get_transition_graph</service>
            <service>perturbation_manager/*parameter*</service>
            <service>perturbation_manager/get_type_description</service>
          </services>
          <services request="ALLOW">
            <service>balance_monitor/set_strategy</service>
          </services>
        </profile>
      </profiles>
    </enclave>
    <enclave path="/sts_monitor/rig_driver">
      <profiles>
        <profile ns="/" node="rig_driver_sim">
          <topics publish="ALLOW">
            <topic>sts/cable_force</topic>
            <topic>sts/rig/pulse_report</topic>
            <topic>diagnostics</topic>
            <topic>rosout</topic>
            <topic>parameter_events</topic>
          </topics>
          <topics subscribe="ALLOW">
            <topic>sts/perturbation/command</topic>
            <topic>sts/rig/heartbeat</topic>
            <topic>sts/estop</topic>
            <topic>parameter_events</topic>
          </topics>
          <services reply="ALLOW">
            <service>rig_driver_sim/*parameter*</service>
            <service>rig_driver_sim/get_type_description</service>
          </services>
        </profile>
      </profiles>
    </enclave>
    <enclave path="/sts_monitor/balance_monitor">
      <profiles>
        <profile ns="/" node="balance_monitor">
          <topics publish="ALLOW">
            <topic>sts/balance_state</topic>
            <topic>sts/alert</topic>
            <topic>sts/trial_events</topic>
            <topic>diagnostics</topic>
            <topic>rosout</topic>
            <topic>parameter_events</topic>
            <topic>balance_monitor/transition_event</topic>
          </topics>
          <topics subscribe="ALLOW">
            <topic>sts/com</topic>
            <topic>sts/markers</topic>
            <topic>sts/cable_force</topic>
            <topic>sts/seat_force</topic>
            <topic>sts/perturbation/cue</topic>
            <topic>parameter_events</topic>
          </topics>
          <services reply="ALLOW">
            <service>balance_monitor/set_strategy</service>
            <service>balance_monitor/load_profile</service>
            <service>balance_monitor/*parameter*</service>
            <service>balance_monitor/get_type_description</service>
            <service>balance_monitor/change_state</service>
            <service>balance_monitor/get_state</service>
            <service>balance_monitor/get_available_states</service>
            <service>balance_monitor/get_available_transitions</service>
            <service>balance_monitor/get_transition_graph</service>
          </services>
        </profile>
      </profiles>
    </enclave>
    <enclave path="/sts_monitor/com_estimator">
      <profiles>
        <profile ns="/" node="com_estimator">
          <topics publish="ALLOW">
            <topic>sts/com</topic>
            <topic>diagnostics</topic>
            <topic>rosout</topic>
            <topic>parameter_events</topic>
          </topics>
          <topics subscribe="ALLOW">
            <topic>sts/markers</topic>
            <topic>parameter_events</topic>
          </topics>
          <services reply="ALLOW">
            <service>com_estimator/*parameter*</service>
            <service>com_estimator/get_type_description</service>
          </services>
        </profile>
      </profiles>
    </enclave>
    <enclave path="/sts_monitor/operator">
      <profiles>
        <profile ns="/" node="operator">
          <topics publish="ALLOW">
            <topic>sts/estop</topic>
            <topic>rosout</topic>
            <topic>parameter_events</topic>
          </topics>
          <topics subscribe="ALLOW">
            <topic>diagnostics</topic>
            <topic>sts/balance_state</topic>
            <topic>sts/alert</topic>
            <topic>sts/trial_events</topic>
            <topic>sts/perturbation/cue</topic>
            <topic>sts/rig/pulse_report</topic>
            <topic>perturbation_manager/transition_event</topic>
            <topic>balance_monitor/transition_event</topic>
            <topic>parameter_events</topic>
          </topics>
          <services request="ALLOW">
            <service>perturbation_manager/arm</service>
            <service>perturbation_manager/change_state</service>
            <service>perturbation_manager/get_state</service>
            <service>balance_monitor/set_strategy</service>
            <service>balance_monitor/load_profile</service>
            <service>balance_monitor/change_state</service>
            <service>balance_monitor/get_state</service>
          </services>
        </profile>
      </profiles>
    </enclave>
    <enclave path="/sts_monitor/estop_button">
      <profiles>
        <profile ns="/" node="estop_button">
          <topics publish="ALLOW">
            <topic>sts/estop</topic>
            <topic>rosout</topic>
          </topics>
        </profile>
      </profiles>
    </enclave>
    <enclave path="/sts_monitor/exo_consumer">
      <profiles>
        <profile ns="/" node="exo_consumer_example">
          <topics publish="ALLOW">
            <topic>sts/exo/mode</topic>
            <topic>diagnostics</topic>
            <topic>rosout</topic>
            <topic>parameter_events</topic>
          </topics>
          <topics subscribe="ALLOW">
            <topic>sts/balance_state</topic>
            <topic>sts/alert</topic>
            <topic>parameter_events</topic>
          </topics>
        </profile>
      </profiles>
    </enclave>
  </enclaves>
</policy>
