<!--
  The paper's 1-link robot (Fig. 4), written for this project: a 0.5 m link of 1 kg on a hinge
  of a fixed base (no free joint). Angle zero = link horizontal (+x), positive = up (the hinge
  turns about -y: +x toward +z). Frames: x forward, y left, z up. The hinge's damping stands
  for the motor's friction.
-->
<mujoco model="one_link">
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
    <joint type="hinge" armature="0.001" damping="0.2" limited="true"/>
    <geom contype="0" conaffinity="0" material="shell"/>
    <motor ctrllimited="true" ctrlrange="-10 10"/>
    <site size="0.012" rgba="1 0.3 0.2 0.6" group="4"/>
  </default>

  <worldbody>
    <geom name="floor" type="plane" size="2 2 0.1" rgba="0.9 0.9 0.92 1"/>
    <geom name="post" type="cylinder" fromto="0 0 0 0 0 1.0" size="0.03" material="dark"/>
    <body name="base" pos="0 0 1.0">
      <site name="base" pos="0 0 0"/>
      <inertial pos="0 0 0" mass="2.0" diaginertia="0.01 0.01 0.01"/>
      <geom name="base" type="box" size="0.06 0.06 0.06" material="dark"/>
      <body name="link" pos="0 0.09 0">
        <joint name="shoulder" axis="0 -1 0" range="-3.2 3.2"/>
        <inertial pos="0.25 0 0" mass="1.0" diaginertia="0.0005 0.021 0.021"/>
        <geom name="link" type="capsule" fromto="0 0 0 0.5 0 0" size="0.025"/>
        <site name="tip" pos="0.5 0 0"/>
      </body>
    </body>
  </worldbody>

  <!-- What the code knows about the robot beyond its dynamics (wbmc.model.model_data): the
       joint a run's figure studies and the body a push acts on (a fixed base: no feet, no
       fall). -->
  <custom>
    <text name="wbmc:studied_joints" data="shoulder"/>
    <text name="wbmc:push_body" data="link"/>
  </custom>

  <keyframe>
    <key name="start" qpos="0.3"/>
    <key name="horizontal" qpos="0.0"/>
  </keyframe>

  <actuator>
    <motor name="shoulder" joint="shoulder"/>
  </actuator>
</mujoco>
