# mocap_adapter: a lab's marker stream -> sts/markers. Values are the node's defaults
# (sts_monitor/ros/mocap_adapter_node.py PARAMS) except where a comment says otherwise; copy this
# file, set input_type/input_topic/marker_map for your capture system, and pass it as
# `mocap_params:=` to the launch file (docs/lab_setup.md).
/**/mocap_adapter:
  ros__parameters:
    input_type: "sts_monitor_msgs/msg/MarkerSet"  # or visualization_msgs/msg/MarkerArray, mocap4r2_msgs/msg/Markers, vicon_bridge/msg/Markers
    input_topic: "mocap/markers"  # the driver's topic (relative: under the launch namespace)
    decoder: ""                 # package.module:function for another message type (plug-in point)
    marker_map: "sts"           # plug-in-gait-left | plug-in-gait-right | sts | /path/to/lab_map.yaml
    scale: 0.0                  # metres per input unit (0.001 for mm); 0 = the marker map's
    anterior: ""                # input axis the seated subject faces (+x, -y, ...); '' = the map's
    up: ""                      # input's vertical axis (+y for Y-up); '' = the map's
    occlusion: ""               # nan | nan_or_zero (0,0,0 is a gap); '' = the map's
    frame_id: "world"
    subject: ""
    input_reliability: "best_effort"
    input_depth: 10
    output_reliability: "best_effort"
    output_depth: 10
    diagnostics_period: 1.0
