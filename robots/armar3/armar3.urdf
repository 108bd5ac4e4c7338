<?xml version="1.0"?>
<!--
  ARMAR-III head on its holonomic platform, for gaze stabilization.
  Written from the kinematic table of gazestab's SPEC §3 (from the public Simox/ArmarX models).
  ROS convention: x forward, y left, z up; metres, radians. At zero pose every frame is aligned
  with the floor frame except the optical frames (z forward, x right, y down).
  Velocity limits: the public models carry 1 rad/s placeholders; we use 1.5 rad/s for the neck
  and 3 rad/s for the eyes (SPEC §3), 1 rad/s for platform and hip.
-->
<robot name="armar3">
  <link name="world"/>
  <link name="Platform"/>
  <link name="Hip"/>
  <link name="NeckBase"/>
  <link name="Neck_1_Link"/>
  <link name="Neck_2_Link"/>
  <link name="Neck_3_Link"/>
  <link name="Head"/>
  <link name="HeadCenter"/>
  <link name="HeadIMU"/>
  <link name="Eyes"/>
  <link name="EyeLeft"/>
  <link name="EyeRight"/>
  <link name="EyeLeftCam"/>
  <link name="EyeRightCam"/>
  <link name="EyeLeftCam_optical"/>
  <link name="EyeRightCam_optical"/>

  <!-- Rotation of the whole robot on the floor: the External Robot perturbation. -->
  <joint name="Platform_Yaw" type="continuous">
    <parent link="world"/><child link="Platform"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit effort="1000" velocity="1.0"/>
  </joint>
  <!-- + = turn left. The Self Robot perturbation. -->
  <joint name="Hip_Yaw" type="revolute">
    <parent link="Platform"/><child link="Hip"/>
    <origin xyz="0.158 0 0.890" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.785" upper="0.785" effort="100" velocity="1.0"/>
  </joint>
  <joint name="NeckBase_Fixed" type="fixed">
    <parent link="Hip"/><child link="NeckBase"/>
    <origin xyz="-0.035 0 0.603" rpy="0 0 0"/>
  </joint>
  <!-- Lower pitch, + = nod down. -->
  <joint name="Neck_1_Pitch" type="revolute">
    <parent link="NeckBase"/><child link="Neck_1_Link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-0.785" upper="0.646" effort="10" velocity="1.5"/>
  </joint>
  <joint name="Neck_2_Roll" type="revolute">
    <parent link="Neck_1_Link"/><child link="Neck_2_Link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.785" upper="0.785" effort="10" velocity="1.5"/>
  </joint>
  <!-- + = turn right. -->
  <joint name="Neck_3_Yaw" type="revolute">
    <parent link="Neck_2_Link"/><child link="Neck_3_Link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 -1"/>
    <limit lower="-0.785" upper="0.785" effort="10" velocity="1.5"/>
  </joint>
  <!-- Upper pitch, + = up. Not used in the paper's experiments (held). -->
  <joint name="Head_Tilt" type="revolute">
    <parent link="Neck_3_Link"/><child link="Head"/>
    <origin xyz="0 0 0.120" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-0.785" upper="0.785" effort="10" velocity="1.5"/>
  </joint>
  <joint name="HeadCenter_Fixed" type="fixed">
    <parent link="Head"/><child link="HeadCenter"/>
    <origin xyz="0 0 0.0545" rpy="0 0 0"/>
  </joint>
  <joint name="HeadIMU_Fixed" type="fixed">
    <parent link="HeadCenter"/><child link="HeadIMU"/>
    <origin xyz="0 0 0.010" rpy="0 0 0"/>
  </joint>
  <!-- Common eye tilt, + = up. -->
  <joint name="Cameras" type="revolute">
    <parent link="HeadCenter"/><child link="Eyes"/>
    <origin xyz="0.100 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-0.349" upper="0.087" effort="5" velocity="3.0"/>
  </joint>
  <!-- Eye pans, + = look right. -->
  <joint name="Eye_Left" type="revolute">
    <parent link="Eyes"/><child link="EyeLeft"/>
    <origin xyz="0 0.0465 0" rpy="0 0 0"/>
    <axis xyz="0 0 -1"/>
    <limit lower="-0.524" upper="0.524" effort="5" velocity="3.0"/>
  </joint>
  <joint name="Eye_Right" type="revolute">
    <parent link="Eyes"/><child link="EyeRight"/>
    <origin xyz="0 -0.0465 0" rpy="0 0 0"/>
    <axis xyz="0 0 -1"/>
    <limit lower="-0.524" upper="0.524" effort="5" velocity="3.0"/>
  </joint>
  <joint name="EyeLeftCam_Fixed" type="fixed">
    <parent link="EyeLeft"/><child link="EyeLeftCam"/>
    <origin xyz="0.020 0 0" rpy="0 0 0"/>
  </joint>
  <joint name="EyeRightCam_Fixed" type="fixed">
    <parent link="EyeRight"/><child link="EyeRightCam"/>
    <origin xyz="0.020 0 0" rpy="0 0 0"/>
  </joint>
  <!-- Optical frames: z forward (along the body x), x right (body −y), y down (body −z). -->
  <joint name="EyeLeftCam_Optical" type="fixed">
    <parent link="EyeLeftCam"/><child link="EyeLeftCam_optical"/>
    <origin xyz="0 0 0" rpy="-1.5707963267948966 0 -1.5707963267948966"/>
  </joint>
  <joint name="EyeRightCam_Optical" type="fixed">
    <parent link="EyeRightCam"/><child link="EyeRightCam_optical"/>
    <origin xyz="0 0 0" rpy="-1.5707963267948966 0 -1.5707963267948966"/>
  </joint>
</robot>
