<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>pwa_bringup</name>
  <version>0.1.0</version>
  <description>Scenario launcher, rosbag2 recorder, bag playback and analysis, the reproduce command and the scenario parameter files.</description>
  <maintainer email="maintainers@pwa-hybrid.org">PWA hybrid-control maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>pwa_runtime</exec_depend>
  <exec_depend>pwa_plant</exec_depend>
  <exec_depend>pwa_controller</exec_depend>
  <exec_depend>mode_switch</exec_depend>
  <exec_depend>diode_circuit</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-rosbags-pip</exec_depend>
  <!-- mcap (PyPI, the independent MCAP reader): pip-only, no rosdep key in the rosdistro
       snapshot we read; requirements-no-ros.txt installs it (docs/rosdep_keys.yaml) -->

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
