<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>pwa_controller</name>
  <version>0.1.0</version>
  <description>Integral-error, feed-forward and state-feedback control with the static dead-zone compensator and the control-value low-pass filter; gain design and stability analysis.</description>
  <maintainer email="maintainers@pwa-hybrid.org">PWA hybrid-control maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>pwa_runtime</exec_depend>
  <exec_depend>pwa_plant</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python-control-pip</exec_depend>
  <exec_depend>python3-cvxpy-pip</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
