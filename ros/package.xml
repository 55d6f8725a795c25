<?xml version="1.0"?>
<!-- So that roslaunch finds intercept_node and the launch file once installed with CMake's
     install step (share/intercept_ros/, lib/intercept_ros/intercept_node). Built with CMake,
     not catkin. -->
<package format="2">
  <name>intercept_ros</name>
  <version>0.1.0</version>
  <description>intercept's ROS 1 node: depth clouds and odometry to MAVROS setpoints</description>
  <maintainer email="intercept@example.invalid">intercept</maintainer>
  <license>see the repository</license>
  <depend>roscpp</depend>
  <depend>sensor_msgs</depend>
  <depend>nav_msgs</depend>
  <depend>geometry_msgs</depend>
  <depend>tf2_msgs</depend>
  <depend>std_msgs</depend>
</package>
