<!--
  The paper's 2-link robot (Fig. 3), written for this project: two 0.4 m links of 1 kg on
  hinges of a fixed base (no free joint), in the vertical x-z plane. Angles zero = both links
  along +x (horizontal), positive = up (each hinge turns about -y). Frames: x forward, y left,
  z up. The hinges' damping stands for the motors' friction.
-->
<mujoco model="two_link">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.001" integrator="implicitfast"/>

  <visual>
    <headlight ambient="0.4 0.4 0.4" diffuse="0.6 0.6 0.6"/>
  </visual>

  <asset>
    <material name="shell" rgba="0.62 0.78 0.90 1"/>
    <material name="dark" rgba="0.22 0.24 0.27 1"/>
  </asset>

  <default>
    <joint type="hinge" armature="0.001" damping="0.4" limited="true"/>
    <geom contype="0" conaffinity="0" material="shell"/>
    <motor ctrllimited="true" ctrlrange="-20 20"/>
    <site size="0.012" rgba="1 0.3 0.2 0.6" group="4"/>
  </default>

  <worldbody>
    <geom name="floor" type="plane" size="2 2 0.1" rgba="0.9 0.9 0.92 1"/>
    <geom name="post" type="cylinder" fromto="0 0 0 0 0 1.0" size="0.03" material="dark"/>
    <body name="base" pos="0 0 1.0">
      <site name="base" pos="0 0 0"/>
      <inertial pos="0 0 0" mass="2.0" diaginertia="0.01 0.01 0.01"/>
      <geom name="base" type="box" size="0.06 0.06 0.06" material="dark"/>
      <body name="link1" pos="0 0.09 0">
        <joint name="joint1" axis="0 -1 0" range="-3.2 3.2"/>
        <inertial pos="0.2 0 0" mass="1.0" diaginertia="0.0004 0.0135 0.0135"/>
        <geom name="link1" type="capsule" fromto="0 0 0 0.4 0 0" size="0.025"/>
        <body name="link2" pos="0.4 0.06 0">
          <joint name="joint2" axis="0 -1 0" range="-2.8 2.8"/>
          <inertial pos="0.2 0 0" mass="1.0" diaginertia="0.0004 0.0135 0.0135"/>
          <geom name="link2" type="capsule" fromto="0 0 0 0.4 0 0" size="0.022"/>
          <site name="tip" pos="0.4 0 0"/>
        </body>
      </body>
    </body>
  </worldbody>

  <!-- What the code knows about the robot beyond its dynamics (wbmc.model.model_data): the
       joints a run's figure studies and the body a push acts on (a fixed base: no feet, no
       fall). -->
  <custom>
    <text name="wbmc:studied_joints" data="joint1 joint2"/>
    <text name="wbmc:push_body" data="link2"/>
  </custom>

  <keyframe>
    <key name="start" qpos="0.3 0.4"/>
    <key name="horizontal" qpos="0.0 0.0"/>
    <key name="spin_joint1" qpos="0.8 0.3" qvel="-1.5 0"/>   <!-- Fig. 3c: w1 < 0 -->
    <key name="spin_joint2" qpos="0.8 0.3" qvel="0 1.5"/>    <!-- Fig. 3d-e: w2 > 0 -->
  </keyframe>

  <actuator>
    <motor name="joint1" joint="joint1"/>
    <motor name="joint2" joint="joint2"/>
  </actuator>
</mujoco>
