# An example of a lab's own marker map (sts_monitor/io/marker_map_file.py describes every key):
# a Y-up capture volume in millimetres, the subject seated facing -z, markers on the left side.
# Pass it as `--marker-map config/marker_maps/example_lab_y_up.yaml` to `sts-monitor import`
# or as the mocap_adapter's marker_map parameter.
name: example-lab-left
units: mm
anterior: "-z"
up: "+y"
zero_is_occluded: true
markers:
  toe: L_MT2        # second metatarsal head (the ball of the foot)
  heel: L_HEEL
  ankle: L_LMAL     # lateral malleolus
  knee: L_LEPI      # lateral femoral epicondyle
  hip: L_GTR        # greater trochanter
  shoulder: L_ACR   # acromion
  head: [L_HEAD, R_HEAD]   # mean of both
