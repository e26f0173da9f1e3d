<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>stewart_dynamics</name>
  <version>0.1.0</version>
  <description>
    Inverse dynamic model (IDM) feedforward for a Gough-Stewart platform,
    after Fried, Djouani, Borojeni and Iqbal: computes the actuator forces
    required to follow a desired platform trajectory and publishes them as a
    feedforward term for the leg controllers.
  </description>
  <maintainer email="maintainer@example.com">stewart_dynamics maintainers</maintainer>
  <license>Apache-2.0</license>

  <!-- setup.py (ament_python) -->
  <build_depend>python3-setuptools</build_depend>

  <!-- ROS packages imported by stewart_dynamics -->
  <exec_depend>rclpy</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <!-- rosgraph_msgs/Clock: stewart_sim_node publishes /clock (publish_clock) -->
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>trajectory_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <!-- rclpy.lifecycle (feedforward_lifecycle_node) and its services' types -->
  <exec_depend>lifecycle_msgs</exec_depend>
  <!-- legs/markers (visualization_msgs/MarkerArray) -->
  <exec_depend>visualization_msgs</exec_depend>
  <!-- launch/stewart_view.launch.py: the node, robot_state_publisher and RViz -->
  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>
  <exec_depend>robot_state_publisher</exec_depend>
  <exec_depend>rviz2</exec_depend>

  <!-- Python packages (requirements.txt pins the tested versions). Keys from rosdistro's
       rosdep/python.yaml. From the system packages: -->
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <!-- scipy: Savitzky-Golay differentiation, QR with column pivoting and the constrained fit of
       the parameter identification (stewart_dynamics/identification.py). -->
  <exec_depend>python3-scipy</exec_depend>
  <!-- numba: a Debian/Ubuntu package only; elsewhere pip install numba. llvmlite has no rosdep
       key of its own: python3-numba depends on it (and pip's numba requires it). -->
  <exec_depend>python3-numba</exec_depend>
  <!-- From pip (rosdep's pip installer): mcap_ros2. Its PyPI dependency mcap (also imported by
       the bag tools) has no rosdep key of its own and comes with it. -->
  <exec_depend>mcap-ros2-support</exec_depend>
  <!-- mujoco (the closed-loop simulation plant, stewart_dynamics.simulation): rosdistro's
       pip key python3-mujoco-pip, defined for debian and ubuntu only. Its PyPI dependencies
       (mujoco-core, glfw, pyopengl) come with it. -->
  <exec_depend>python3-mujoco-pip</exec_depend>
  <!-- rosbags (from pip): the bag tools read every rosbag2 shape with it (mcap and sqlite3
       storage, split, compressed) and use its Jazzy type store as the reference CDR codec. -->
  <exec_depend>python3-rosbags-pip</exec_depend>
  <!-- dask (dask[distributed], from pip; optional): replay and sizing of many bags in parallel
       (the jobs and scheduler options). dask has no rosdep key in rosdistro's rosdep/python.yaml, so it is
       not declared here: install it with pip where the parallel fleet runs are needed
       (requirements.txt pins it); without it the many-bag commands run one bag at a time. -->

  <test_depend>python3-pytest</test_depend>
  <!-- test/model/test_urdf.py: an independent URDF consumer (pin on PyPI) and urdfdom's
       check_urdf -->
  <test_depend>pinocchio</test_depend>
  <test_depend>liburdfdom-tools</test_depend>
  <!-- test_flake8.py / test_pep257.py, as in the ROS 2 ament_python template -->
  <test_depend>ament_flake8</test_depend>
  <test_depend>ament_pep257</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
