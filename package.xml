<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>affordance_predictor</name>
  <version>0.1.0</version>
  <description>
    Anticipates where a person will put down a carried object and where the right hand will
    grasp next (affordance densities), and predicts the full-body motion 1.5 s ahead with a
    goal-conditioned recurrent model, published at 20 Hz.
  </description>
  <maintainer email="maintainers@affordance-predictor.dev">affordance_predictor maintainers</maintainer>
  <license>BSD-3-Clause</license>

  <!-- Every key below resolves with rosdep on Jazzy (rosdistro's base/python.yaml and the jazzy
       distribution). Four Python dependencies have no Jazzy key and come from PyPI instead
       (pip install -r requirements.txt, see the README, "Installing into a ROS workspace"):
       torch (python3-torch does not resolve on Ubuntu 24.04, python3-pytorch-pip is retired),
       mcap, mcap-ros2-support and rosbags. test/test_package.py checks this list against the
       package's imports. -->
  <exec_depend>rclpy</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>trajectory_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>
  <exec_depend>pinocchio</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-h5py</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-tqdm</exec_depend>

  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-hypothesis</test_depend>
  <test_depend>python3-scipy</test_depend>
  <test_depend>python3-catkin-pkg</test_depend>
  <test_depend>ament_index_python</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
