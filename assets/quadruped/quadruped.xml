<!--
  A 12-dof quadruped written for this project (the paper's transfer claim, "the
  concepts ... transferable to multi-legged robots, such as quadrupeds"): a 8 kg trunk on a
  free joint, four legs of hip abduction (x), hip flexion (y) and knee (y), 0.18 m thigh and
  shank, point feet (spheres: each a 3D contact for the controller). Masses, lengths and limits
  are plausible for a small quadruped (15.8 kg), not a real robot's. Frames: x forward,
  y left, z up; legs hang straight down at q = 0.
-->
<mujoco model="quadruped">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.001" integrator="implicitfast" cone="elliptic" impratio="10"/>

  <visual>
    <headlight ambient="0.4 0.4 0.4" diffuse="0.6 0.6 0.6"/>
  </visual>

  <asset>
    <material name="shell" rgba="0.62 0.78 0.90 1"/>
    <material name="dark" rgba="0.22 0.24 0.27 1"/>
    <material name="sole" rgba="0.15 0.16 0.18 1"/>
  </asset>

  <default>
    <joint type="hinge" armature="0.01" damping="0.3" limited="true"/>
    <geom contype="2" conaffinity="0" condim="3" friction="1.0 0.02 0.002" material="shell"
          solref="0.004 1" solimp="0.95 0.99 0.001"/>
    <motor ctrllimited="true" ctrlrange="-30 30"/>
    <site size="0.012" rgba="1 0.3 0.2 0.6" group="4"/>
    <default class="foot">
      <geom type="sphere" size="0.022" contype="2" conaffinity="0" condim="3" material="sole"/>
    </default>
  </default>

  <worldbody>
    <geom name="floor" type="plane" size="0 0 0.05" contype="0" conaffinity="2" condim="3"
          friction="1.0 0.02 0.002" rgba="0.9 0.9 0.92 1"/>
    <body name="trunk" pos="0 0 0.33">
      <freejoint name="root"/>
      <inertial pos="0 0 0" mass="8.0" diaginertia="0.05 0.17 0.19"/>
      <geom name="trunk" type="box" size="0.26 0.1 0.05"/>
      <site name="trunk" pos="0 0 0"/>
      <body name="fl_hip" pos="0.22 0.11 0">
        <joint name="fl_hip_ab" axis="1 0 0" range="-0.6 0.6"/>
        <inertial pos="0 0.03 0" mass="0.6" diaginertia="0.0006 0.0006 0.0006"/>
        <geom name="fl_hip" type="cylinder" fromto="-0.03 0 0 0.03 0 0" size="0.035" material="dark"/>
        <body name="fl_thigh" pos="0 0.06 0">
          <joint name="fl_hip_fl" axis="0 1 0" range="-1.6 1.6"/>
          <inertial pos="0 0 -0.08" mass="1.0" diaginertia="0.004 0.004 0.0008"/>
          <geom name="fl_thigh" type="capsule" fromto="0 0 0 0 0 -0.18" size="0.025"/>
          <body name="fl_shank" pos="0 0 -0.18">
            <joint name="fl_knee" axis="0 1 0" range="-2.6 -0.1"/>
            <inertial pos="0 0 -0.08" mass="0.35" diaginertia="0.0015 0.0015 0.0002"/>
            <geom name="fl_shank" type="capsule" fromto="0 0 0 0 0 -0.18" size="0.016" material="dark"/>
            <geom name="fl_foot" class="foot" pos="0 0 -0.18"/>
            <site name="fl_foot" pos="0 0 -0.18"/>
            <site name="fl_foot_touch" pos="0 0 -0.18" type="sphere" size="0.028" group="5"/>
          </body>
        </body>
      </body>
      <body name="fr_hip" pos="0.22 -0.11 0">
        <joint name="fr_hip_ab" axis="1 0 0" range="-0.6 0.6"/>
        <inertial pos="0 -0.03 0" mass="0.6" diaginertia="0.0006 0.0006 0.0006"/>
        <geom name="fr_hip" type="cylinder" fromto="-0.03 0 0 0.03 0 0" size="0.035" material="dark"/>
        <body name="fr_thigh" pos="0 -0.06 0">
          <joint name="fr_hip_fl" axis="0 1 0" range="-1.6 1.6"/>
          <inertial pos="0 0 -0.08" mass="1.0" diaginertia="0.004 0.004 0.0008"/>
          <geom name="fr_thigh" type="capsule" fromto="0 0 0 0 0 -0.18" size="0.025"/>
          <body name="fr_shank" pos="0 0 -0.18">
            <joint name="fr_knee" axis="0 1 0" range="-2.6 -0.1"/>
            <inertial pos="0 0 -0.08" mass="0.35" diaginertia="0.0015 0.0015 0.0002"/>
            <geom name="fr_shank" type="capsule" fromto="0 0 0 0 0 -0.18" size="0.016" material="dark"/>
            <geom name="fr_foot" class="foot" pos="0 0 -0.18"/>
            <site name="fr_foot" pos="0 0 -0.18"/>
            <site name="fr_foot_touch" pos="0 0 -0.18" type="sphere" size="0.028" group="5"/>
          </body>
        </body>
      </body>
      <body name="hl_hip" pos="-0.22 0.11 0">
        <joint name="hl_hip_ab" axis="1 0 0" range="-0.6 0.6"/>
        <inertial pos="0 0.03 0" mass="0.6" diaginertia="0.0006 0.0006 0.0006"/>
        <geom name="hl_hip" type="cylinder" fromto="-0.03 0 0 0.03 0 0" size="0.035" material="dark"/>
        <body name="hl_thigh" pos="0 0.06 0">
          <joint name="hl_hip_fl" axis="0 1 0" range="-1.6 1.6"/>
          <inertial pos="0 0 -0.08" mass="1.0" diaginertia="0.004 0.004 0.0008"/>
          <geom name="hl_thigh" type="capsule" fromto="0 0 0 0 0 -0.18" size="0.025"/>
          <body name="hl_shank" pos="0 0 -0.18">
            <joint name="hl_knee" axis="0 1 0" range="-2.6 -0.1"/>
            <inertial pos="0 0 -0.08" mass="0.35" diaginertia="0.0015 0.0015 0.0002"/>
            <geom name="hl_shank" type="capsule" fromto="0 0 0 0 0 -0.18" size="0.016" material="dark"/>
            <geom name="hl_foot" class="foot" pos="0 0 -0.18"/>
            <site name="hl_foot" pos="0 0 -0.18"/>
            <site name="hl_foot_touch" pos="0 0 -0.18" type="sphere" size="0.028" group="5"/>
          </body>
        </body>
      </body>
      <body name="hr_hip" pos="-0.22 -0.11 0">
        <joint name="hr_hip_ab" axis="1 0 0" range="-0.6 0.6"/>
        <inertial pos="0 -0.03 0" mass="0.6" diaginertia="0.0006 0.0006 0.0006"/>
        <geom name="hr_hip" type="cylinder" fromto="-0.03 0 0 0.03 0 0" size="0.035" material="dark"/>
        <body name="hr_thigh" pos="0 -0.06 0">
          <joint name="hr_hip_fl" axis="0 1 0" range="-1.6 1.6"/>
          <inertial pos="0 0 -0.08" mass="1.0" diaginertia="0.004 0.004 0.0008"/>
          <geom name="hr_thigh" type="capsule" fromto="0 0 0 0 0 -0.18" size="0.025"/>
          <body name="hr_shank" pos="0 0 -0.18">
            <joint name="hr_knee" axis="0 1 0" range="-2.6 -0.1"/>
            <inertial pos="0 0 -0.08" mass="0.35" diaginertia="0.0015 0.0015 0.0002"/>
            <geom name="hr_shank" type="capsule" fromto="0 0 0 0 0 -0.18" size="0.016" material="dark"/>
            <geom name="hr_foot" class="foot" pos="0 0 -0.18"/>
            <site name="hr_foot" pos="0 0 -0.18"/>
            <site name="hr_foot_touch" pos="0 0 -0.18" type="sphere" size="0.028" group="5"/>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <!-- What the code knows about the robot beyond its dynamics (wbmc.model.model_data): the
       point feet that may be supports (each foot's geom and touch sensor are named after
       it), the body a push acts on, and the fall rule (the trunk below 60 % of its start
       height, or tilted more than 50 deg). -->
  <custom>
    <text name="wbmc:feet" data="fl_foot fr_foot hl_foot hr_foot"/>
    <text name="wbmc:push_body" data="trunk"/>
    <numeric name="wbmc:fall_height_fraction" data="0.6"/>
    <numeric name="wbmc:fall_tilt_deg" data="50"/>
  </custom>

  <keyframe>
    <key name="stand" qpos="0 0 0.3086 1 0 0 0 0.0 0.65 -1.3 0.0 0.65 -1.3 0.0 0.65 -1.3 0.0 0.65 -1.3"/>
  </keyframe>

  <sensor>
    <touch name="fl_foot_touch" site="fl_foot_touch"/>
    <touch name="fr_foot_touch" site="fr_foot_touch"/>
    <touch name="hl_foot_touch" site="hl_foot_touch"/>
    <touch name="hr_foot_touch" site="hr_foot_touch"/>
  </sensor>

  <actuator>
    <motor name="fl_hip_ab" joint="fl_hip_ab"/>
    <motor name="fl_hip_fl" joint="fl_hip_fl"/>
    <motor name="fl_knee" joint="fl_knee"/>
    <motor name="fr_hip_ab" joint="fr_hip_ab"/>
    <motor name="fr_hip_fl" joint="fr_hip_fl"/>
    <motor name="fr_knee" joint="fr_knee"/>
    <motor name="hl_hip_ab" joint="hl_hip_ab"/>
    <motor name="hl_hip_fl" joint="hl_hip_fl"/>
    <motor name="hl_knee" joint="hl_knee"/>
    <motor name="hr_hip_ab" joint="hr_hip_ab"/>
    <motor name="hr_hip_fl" joint="hr_hip_fl"/>
    <motor name="hr_knee" joint="hr_knee"/>
  </actuator>
</mujoco>
