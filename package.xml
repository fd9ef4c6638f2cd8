<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>sts_monitor</name>
  <version>0.1.0</version>
  <description>
    Real-time sit-to-stand balance monitoring for biomechanics and rehabilitation-robotics labs.
    Estimates the body centre of mass from motion capture, segments each rise online, checks the
    state against subject-specific Stability Basins (Holmes et al. 2020) and Pai-Patton balance
    maps (Pena Cabra and Watanabe 2013), and publishes risk alerts for exoskeleton controllers and
    perturbation triggers for a cable-pull rig. Offline tools fit the basins from calibration
    bags, evaluate them leave-one-out, replay bags and synthesise sessions.
  </description>
  <maintainer email="sts-monitor@example.org">sts_monitor developers</maintainer>
  <license>Apache-2.0</license>

  <buildtool_depend>ament_python</buildtool_depend>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <exec_depend>sts_monitor_msgs</exec_depend>
  <!-- launch/sts_monitor.launch.py -->
  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <!-- pip only, no rosdep key: pip install -r requirements/jazzy.txt (rosbags 0.11.9 for bags,
       ezc3d 1.7.2 for `sts-monitor import` of C3D files), see README -->

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
