<?xml version="1.0"?>
<!-- A small synthetic humanoid head for tests (not ARMAR-III), written for gazestab. It has
     what published humanoid models often have and ARMAR-III's URDF does not:
     - the root at z = 0 and the robot facing −x (its right is +y);
     - placeholder velocity limits (50000 rad/s), as simulators' exports carry;
     - an elbow whose zero position lies outside its limits [0.262, 2.5];
     - mirrored eye pan limits: left [−0.52, 0.96], right [−0.96, 0.52];
     - no separate optical-frame link: each eye link's frame is the optical frame
       (z forward, x right, y down), so the pan axis is −y there;
     - a hip yaw whose axis points down (0 0 −1), the platform's up. -->
<robot name="testhead">
  <link name="base_link"/>
  <link name="platform"/>
  <link name="torso"/>
  <link name="upper_arm_left"/>
  <link name="forearm_left"/>
  <link name="neck_link"/>
  <link name="head"/>
  <link name="head_imu"/>
  <link name="eyes_tilt_link"/>
  <link name="eye_left"/>
  <link name="eye_right"/>

  <joint name="platform_yaw" type="revolute">
    <parent link="base_link"/><child link="platform"/>
    <origin xyz="0 0 0.1" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-3.14" upper="3.14" effort="100" velocity="50000"/>
  </joint>
  <joint name="hip_yaw" type="revolute">
    <parent link="platform"/><child link="torso"/>
    <origin xyz="0 0 0.8" rpy="0 0 0"/><axis xyz="0 0 -1"/>
    <limit lower="-1.0" upper="1.0" effort="100" velocity="50000"/>
  </joint>
  <joint name="shoulder_left" type="revolute">
    <parent link="torso"/><child link="upper_arm_left"/>
    <origin xyz="0 -0.2 0.3" rpy="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-1.5" upper="1.5" effort="50" velocity="50000"/>
  </joint>
  <joint name="elbow_left" type="revolute">
    <parent link="upper_arm_left"/><child link="forearm_left"/>
    <origin xyz="0 0 -0.3" rpy="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="0.262" upper="2.5" effort="50" velocity="50000"/>
  </joint>
  <joint name="neck_pitch" type="revolute">
    <parent link="torso"/><child link="neck_link"/>
    <origin xyz="0 0 0.4" rpy="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-0.5" upper="0.5" effort="20" velocity="50000"/>
  </joint>
  <joint name="neck_yaw" type="revolute">
    <parent link="neck_link"/><child link="head"/>
    <origin xyz="0 0 0.1" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-1.2" upper="1.2" effort="20" velocity="50000"/>
  </joint>
  <joint name="head_imu_joint" type="fixed">
    <parent link="head"/><child link="head_imu"/>
    <origin xyz="0 0 0.08" rpy="0 0 0"/>
  </joint>
  <joint name="eyes_tilt" type="revolute">
    <parent link="head"/><child link="eyes_tilt_link"/>
    <origin xyz="-0.07 0 0.05" rpy="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-0.6" upper="0.6" effort="2" velocity="50000"/>
  </joint>
  <joint name="eye_left_pan" type="revolute">
    <parent link="eyes_tilt_link"/><child link="eye_left"/>
    <origin xyz="-0.01 -0.034 0" rpy="-1.5707963267948966 0 1.5707963267948966"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-0.52" upper="0.96" effort="1" velocity="50000"/>
  </joint>
  <joint name="eye_right_pan" type="revolute">
    <parent link="eyes_tilt_link"/><child link="eye_right"/>
    <origin xyz="-0.01 0.034 0" rpy="-1.5707963267948966 0 1.5707963267948966"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-0.96" upper="0.52" effort="1" velocity="50000"/>
  </joint>
</robot>
