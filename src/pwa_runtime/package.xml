<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>pwa_runtime</name>
  <version>0.1.0</version>
  <description>The lockstep runtime every node of the graph uses: self-describing Float64MultiArray topic specs and their CDR fast path, the lockstep protocol's bookkeeping (step gates, stepper, step join), parameter tables, the spin loop, the generic stepper node and test helpers. Knows nothing of hydraulics, diodes or the thesis.</description>
  <maintainer email="maintainers@pwa-hybrid.org">PWA hybrid-control maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>

  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-rosbags-pip</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
