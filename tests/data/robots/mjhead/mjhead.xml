<!--
  A small MJCF head for gazestab's tests (not ARMAR-III): a torso yaw (the perturbation), a
  neck with yaw and pitch, a common eye tilt, two eye pans with a camera inside each eye body,
  and an IMU site with a gyro on the head. Joints have anchors off their body's origin and
  bodies have rotated frames, so the MJCF reader's frame handling is exercised. Masses are
  rough (kg, boxes and spheres); MuJoCo computes inertias from the geoms.
-->
<mujoco model="mjhead">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.001" gravity="0 0 -9.81"/>
  <worldbody>
    <body name="torso" pos="0 0 1.0">
      <joint name="torso_yaw" type="hinge" axis="0 0 1" range="-0.8 0.8"/>
      <geom type="box" size="0.15 0.2 0.3" pos="0 0 -0.3" mass="20"/>
      <body name="neck" pos="0.02 0 0.05" quat="0.9961946980917455 0 0 0.08715574274765817">
        <joint name="neck_yaw" type="hinge" axis="0 0 1" pos="0.01 0 0" range="-1.0 1.0"/>
        <geom type="capsule" size="0.03 0.04" pos="0 0 0.04" mass="0.6"/>
        <body name="head" pos="0 0 0.1">
          <joint name="neck_pitch" type="hinge" axis="0 1 0" pos="0 0 -0.02" range="-0.6 0.6"/>
          <geom type="box" size="0.08 0.09 0.08" pos="0.02 0 0.06" mass="2.5"/>
          <site name="imu" pos="0 0.01 0.08" quat="0.7071067811865476 0 0 0.7071067811865476"/>
          <body name="eyes" pos="0.08 0 0.06">
            <joint name="eye_tilt" type="hinge" axis="0 -1 0" range="-0.4 0.2"/>
            <geom type="box" size="0.02 0.06 0.015" mass="0.2"/>
            <body name="eye_left" pos="0 0.035 0">
              <joint name="eye_left_pan" type="hinge" axis="0 0 -1" pos="-0.005 0 0" range="-0.6 0.6"/>
              <geom type="sphere" size="0.015" pos="0.01 0 0" mass="0.05"/>
              <camera name="cam_left" pos="0.02 0 0" quat="0.5 0.5 -0.5 -0.5" fovy="50"/>
            </body>
            <body name="eye_right" pos="0 -0.035 0">
              <joint name="eye_right_pan" type="hinge" axis="0 0 -1" pos="-0.005 0 0" range="-0.6 0.6"/>
              <geom type="sphere" size="0.015" pos="0.01 0 0" mass="0.05"/>
              <camera name="cam_right" pos="0.02 0 0" quat="0.5 0.5 -0.5 -0.5" fovy="50"/>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
  <sensor>
    <gyro name="head_gyro" site="imu"/>
  </sensor>
</mujoco>
