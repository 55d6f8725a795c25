<!-- intercept_node between a depth camera driver and MAVROS (ROS 1; README.md, "On a vehicle",
     has the install step and the commands). Not tested here against PX4 SITL or a vehicle.
       roslaunch intercept_ros intercept.launch extrinsics:=0.1,0,0,-0.5,0.5,-0.5,0.5
-->
<launch>
  <arg name="cloud_topic" default="/camera/depth/color/points"/>
  <arg name="odom_topic" default="/mavros/local_position/odom"/>
  <arg name="setpoint_topic" default="/mavros/setpoint_position/local"/>
  <arg name="world_frame" default="map"/>
  <arg name="body_frame" default="base_link"/>
  <arg name="estimator" default="ekf-drag-magnus"/>
  <arg name="planner" default="fastest"/>
  <!-- X,Y,Z,QX,QY,QZ,QW of the camera optical frame in the body frame; empty: from /tf_static -->
  <arg name="extrinsics" default=""/>
  <arg name="detector_config" default=""/>
  <!-- SCHED_FIFO priority of the node's callback thread, 0: off (needs CAP_SYS_NICE or root) -->
  <arg name="realtime_priority" default="0"/>

  <node name="intercept_node" pkg="intercept_ros" type="intercept_node" output="screen"
        required="true">
    <param name="cloud_topic" value="$(arg cloud_topic)"/>
    <param name="odom_topic" value="$(arg odom_topic)"/>
    <param name="setpoint_topic" value="$(arg setpoint_topic)"/>
    <param name="world_frame" value="$(arg world_frame)"/>
    <param name="body_frame" value="$(arg body_frame)"/>
    <param name="estimator" value="$(arg estimator)"/>
    <param name="planner" value="$(arg planner)"/>
    <param name="detector_config" value="$(arg detector_config)"/>
    <param name="extrinsics" value="$(arg extrinsics)" unless="$(eval extrinsics == '')"/>
    <param name="realtime_priority" value="$(arg realtime_priority)"/>
    <!-- The detector's thresholds and the UAV's limits (PX4's MPC_*), library defaults:
    <rosparam param="detection/rgb_min">[190, 60, 0]</rosparam>
    <rosparam param="detection/rgb_max">[255, 190, 110]</rosparam>
    <param name="detection/ball_radius" value="0.02"/>
    <param name="detection/min_points" value="5"/>
    <param name="uav/max_horizontal_speed" value="12.0"/>
    <param name="uav/max_horizontal_acceleration" value="5.0"/>
    <param name="uav/max_speed_up" value="3.0"/>
    <param name="uav/max_speed_down" value="1.5"/>
    <param name="uav/max_tilt_deg" value="45"/>
    <param name="catch_radius" value="0.2"/>
    The camera's intrinsics for the image observation (cat-mouse-yaw); the sim's camera by
    default; a RealSense's from its camera_info K = [fx 0 cx; 0 fy cy; 0 0 1]:
    <param name="camera/width" value="640"/>
    <param name="camera/height" value="480"/>
    <param name="camera/fx" value="554.38"/>
    <param name="camera/fy" value="554.38"/>
    <param name="camera/cx" value="320"/>
    <param name="camera/cy" value="240"/>
    -->
  </node>
</launch>
