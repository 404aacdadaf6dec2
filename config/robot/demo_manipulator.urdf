<?xml version="1.0"?>
<!-- safetrack demo mobile manipulator. Base frame base_link: on the floor under the platform
     centre, x forward, y left, z up. Collision geometry only (primitives, one STL mesh).
       * platform 0.8 x 0.6 m, top at z = 0.45 m
       * two planar lidars at opposite corners, z = 0.2 m:
           front-left  (0.4, 0.3),  yaw  45 deg
           rear-right (-0.4, -0.3), yaw -135 deg
       * two rear depth cameras (Kinect-sized) on pan/tilt mounts at the rear top corners,
         looking backwards-outwards (yaw +-150 deg) at pan = tilt = 0; positive tilt looks down.
         Each has an optical frame (z forward, x right, y down) for the depth images.
       * a 6-axis arm on the platform top at x = 0.15 m (all joints 0: arm straight up),
         joint 6 continuous, and a prismatic gripper finger; the palm is an STL mesh. -->
<robot name="safetrack_demo_manipulator">
  <link name="base_link">
    <collision>
      <origin xyz="0 0 0.275" rpy="0 0 0"/>
      <geometry><box size="0.8 0.6 0.35"/></geometry>
    </collision>
  </link>

  <!-- lidars -->
  <link name="lidar_front_left_link">
    <collision><geometry><cylinder radius="0.05" length="0.08"/></geometry></collision>
  </link>
  <joint name="lidar_front_left_joint" type="fixed">
    <parent link="base_link"/><child link="lidar_front_left_link"/>
    <origin xyz="0.4 0.3 0.2" rpy="0 0 0.785398163397"/>
  </joint>
  <link name="lidar_rear_right_link">
    <collision><geometry><cylinder radius="0.05" length="0.08"/></geometry></collision>
  </link>
  <joint name="lidar_rear_right_joint" type="fixed">
    <parent link="base_link"/><child link="lidar_rear_right_link"/>
    <origin xyz="-0.4 -0.3 0.2" rpy="0 0 -2.356194490192"/>
  </joint>

  <!-- rear-left depth camera on a pan/tilt mount -->
  <link name="camera_rear_left_pan_link">
    <collision>
      <origin xyz="0 0 0.05"/>
      <geometry><cylinder radius="0.03" length="0.1"/></geometry>
    </collision>
  </link>
  <joint name="camera_rear_left_pan_joint" type="revolute">
    <parent link="base_link"/><child link="camera_rear_left_pan_link"/>
    <origin xyz="-0.35 0.22 0.45" rpy="0 0 2.617993877991"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.5708" upper="1.5708" velocity="1.0" effort="5"/>
  </joint>
  <link name="camera_rear_left_link">
    <collision>
      <origin xyz="0 0 0.04"/>
      <geometry><box size="0.07 0.28 0.07"/></geometry>
    </collision>
  </link>
  <joint name="camera_rear_left_tilt_joint" type="revolute">
    <parent link="camera_rear_left_pan_link"/><child link="camera_rear_left_link"/>
    <origin xyz="0 0 0.1"/>
    <axis xyz="0 1 0"/>
    <limit lower="-0.5" upper="1.0" velocity="1.0" effort="5"/>
  </joint>
  <link name="camera_rear_left_optical_frame"/>
  <joint name="camera_rear_left_optical_joint" type="fixed">
    <parent link="camera_rear_left_link"/><child link="camera_rear_left_optical_frame"/>
    <origin xyz="0.035 0 0.04" rpy="-1.570796326795 0 -1.570796326795"/>
  </joint>

  <!-- rear-right depth camera on a pan/tilt mount -->
  <link name="camera_rear_right_pan_link">
    <collision>
      <origin xyz="0 0 0.05"/>
      <geometry><cylinder radius="0.03" length="0.1"/></geometry>
    </collision>
  </link>
  <joint name="camera_rear_right_pan_joint" type="revolute">
    <parent link="base_link"/><child link="camera_rear_right_pan_link"/>
    <origin xyz="-0.35 -0.22 0.45" rpy="0 0 -2.617993877991"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.5708" upper="1.5708" velocity="1.0" effort="5"/>
  </joint>
  <link name="camera_rear_right_link">
    <collision>
      <origin xyz="0 0 0.04"/>
      <geometry><box size="0.07 0.28 0.07"/></geometry>
    </collision>
  </link>
  <joint name="camera_rear_right_tilt_joint" type="revolute">
    <parent link="camera_rear_right_pan_link"/><child link="camera_rear_right_link"/>
    <origin xyz="0 0 0.1"/>
    <axis xyz="0 1 0"/>
    <limit lower="-0.5" upper="1.0" velocity="1.0" effort="5"/>
  </joint>
  <link name="camera_rear_right_optical_frame"/>
  <joint name="camera_rear_right_optical_joint" type="fixed">
    <parent link="camera_rear_right_link"/><child link="camera_rear_right_optical_frame"/>
    <origin xyz="0.035 0 0.04" rpy="-1.570796326795 0 -1.570796326795"/>
  </joint>

  <!-- 6-axis arm -->
  <link name="arm_base_link">
    <collision>
      <origin xyz="0 0 0.03"/>
      <geometry><cylinder radius="0.08" length="0.06"/></geometry>
    </collision>
  </link>
  <joint name="arm_base_joint" type="fixed">
    <parent link="base_link"/><child link="arm_base_link"/>
    <origin xyz="0.15 0 0.45"/>
  </joint>
  <link name="arm_link1">
    <collision>
      <origin xyz="0 0 0.06"/>
      <geometry><cylinder radius="0.06" length="0.12"/></geometry>
    </collision>
  </link>
  <joint name="arm_joint1" type="revolute">
    <parent link="arm_base_link"/><child link="arm_link1"/>
    <origin xyz="0 0 0.06"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.1416" upper="3.1416" velocity="2.0" effort="150"/>
  </joint>
  <link name="arm_link2">
    <collision>
      <geometry><sphere radius="0.06"/></geometry>
    </collision>
    <collision>
      <origin xyz="0 0 0.2"/>
      <geometry><cylinder radius="0.05" length="0.4"/></geometry>
    </collision>
  </link>
  <joint name="arm_joint2" type="revolute">
    <parent link="arm_link1"/><child link="arm_link2"/>
    <origin xyz="0 0 0.12"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.0" upper="2.0" velocity="2.0" effort="150"/>
  </joint>
  <link name="arm_link3">
    <collision>
      <geometry><sphere radius="0.05"/></geometry>
    </collision>
    <collision>
      <origin xyz="0 0 0.175"/>
      <geometry><cylinder radius="0.04" length="0.35"/></geometry>
    </collision>
  </link>
  <joint name="arm_joint3" type="revolute">
    <parent link="arm_link2"/><child link="arm_link3"/>
    <origin xyz="0 0 0.4"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.6" upper="2.6" velocity="2.0" effort="100"/>
  </joint>
  <link name="arm_link4">
    <collision>
      <origin xyz="0 0 0.05"/>
      <geometry><box size="0.07 0.07 0.1"/></geometry>
    </collision>
  </link>
  <joint name="arm_joint4" type="revolute">
    <parent link="arm_link3"/><child link="arm_link4"/>
    <origin xyz="0 0 0.35"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.0" upper="2.0" velocity="3.0" effort="30"/>
  </joint>
  <link name="arm_link5">
    <collision>
      <origin xyz="0 0 0.03"/>
      <geometry><cylinder radius="0.04" length="0.06"/></geometry>
    </collision>
  </link>
  <joint name="arm_joint5" type="revolute">
    <parent link="arm_link4"/><child link="arm_link5"/>
    <origin xyz="0 0 0.1"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.1416" upper="3.1416" velocity="3.0" effort="30"/>
  </joint>
  <link name="arm_link6">
    <collision>
      <geometry><mesh filename="meshes/gripper_palm.stl"/></geometry>
    </collision>
  </link>
  <joint name="arm_joint6" type="continuous">
    <parent link="arm_link5"/><child link="arm_link6"/>
    <origin xyz="0 0 0.06"/>
    <axis xyz="0 0 1"/>
  </joint>
  <link name="gripper_finger_link">
    <collision>
      <origin xyz="0 0 0.03"/>
      <geometry><box size="0.02 0.015 0.06"/></geometry>
    </collision>
  </link>
  <joint name="gripper_finger_joint" type="prismatic">
    <parent link="arm_link6"/><child link="gripper_finger_link"/>
    <origin xyz="0 0 0.06"/>
    <axis xyz="0 1 0"/>
    <limit lower="0.0" upper="0.04" velocity="0.1" effort="20"/>
  </joint>
</robot>
