<!--
  A small floating-base robot with point feet, written for this project (bring-your-robot tests) in the
  style of third-party models: a 3.6 kg trunk on a free joint, four legs of hip roll (about
  x), hip pitch and knee (both about y), 0.16 m thigh and shank, and a small sphere geom
  (5 mm radius) at each shank's end as its foot; 7 kg in all. No sites on the feet, no touch
  sensors, no keyframe and no wbmc custom data: a scene names the foot geoms as contacts and
  stands the robot with initial_q and base_height. Angles in degrees, motors with a gear of
  20 and a ctrlrange of +-1 (+-20 N m at the joint) listed in another order than the joints.
  Frames: x forward, y left, z up; at q = 0 the legs hang straight down (the trunk 0.32 m
  above the feet' centres).
  Why hip roll: with hip pitch and knee only, the four feet's sideways velocities depend on
  the base alone, through v_y + h w_x and w_z: the 12 x 14 foot Jacobian has rank 10, and the
  trunk can roll and sway sideways with the feet held (it fell in 0.6 s under gravity
  compensation). With hip roll it has rank 12, like assets/quadruped/.
  Why small feet: the controller holds a sphere's centre, MuJoCo its lowest point; the two
  differ by the radius, and gravity compensation leaves the legs' rolling on the spheres
  unbalanced: the joints drift about 1 rad per metre of radius in 3 s (0.019 rad at
  20 mm, 0.005 rad at 5 mm).
-->
<mujoco model="pointfoot_walker">
  <compiler angle="degree" autolimits="true"/>
  <option timestep="0.001" integrator="implicitfast" cone="elliptic" impratio="10"/>

  <default>
    <joint type="hinge" axis="0 1 0" armature="0.01" damping="0.3"/>
    <geom contype="0" conaffinity="0" rgba="0.62 0.78 0.90 1"/>
    <motor gear="20" ctrlrange="-1 1"/>
    <default class="foot">
      <geom type="sphere" size="0.005" contype="1" conaffinity="0" condim="3"
            friction="1.0 0.02 0.002" solref="0.004 1" solimp="0.95 0.99 0.001" mass="0.05"
            rgba="0.15 0.16 0.18 1"/>
    </default>
  </default>

  <worldbody>
    <geom name="floor" type="plane" size="0 0 0.05" contype="1" conaffinity="1" condim="3"
          friction="1.0 0.02 0.002" rgba="0.9 0.9 0.92 1"/>
    <body name="trunk" pos="0 0 0.4">
      <freejoint name="root"/>
      <geom name="trunk" type="box" size="0.18 0.09 0.04" mass="3.6"/>
      <body name="fl_hip_link" pos="0.15 0.11 0">
        <joint name="fl_hip_roll" axis="1 0 0" range="-35 35"/>
        <geom name="fl_hip_link" type="cylinder" fromto="-0.025 0 0 0.025 0 0" size="0.025" mass="0.1"/>
        <body name="fl_thigh" pos="0 0 0">
          <joint name="fl_hip" range="-90 90"/>
          <geom name="fl_thigh" type="capsule" fromto="0 0 0 0 0 -0.16" size="0.02" mass="0.5"/>
          <body name="fl_shank" pos="0 0 -0.16">
            <joint name="fl_knee" range="-150 -5"/>
            <geom name="fl_shank" type="capsule" fromto="0 0 0 0 0 -0.16" size="0.014" mass="0.2"/>
            <geom name="fl_foot" class="foot" pos="0 0 -0.16"/>
          </body>
        </body>
      </body>
      <body name="fr_hip_link" pos="0.15 -0.11 0">
        <joint name="fr_hip_roll" axis="1 0 0" range="-35 35"/>
        <geom name="fr_hip_link" type="cylinder" fromto="-0.025 0 0 0.025 0 0" size="0.025" mass="0.1"/>
        <body name="fr_thigh" pos="0 0 0">
          <joint name="fr_hip" range="-90 90"/>
          <geom name="fr_thigh" type="capsule" fromto="0 0 0 0 0 -0.16" size="0.02" mass="0.5"/>
          <body name="fr_shank" pos="0 0 -0.16">
            <joint name="fr_knee" range="-150 -5"/>
            <geom name="fr_shank" type="capsule" fromto="0 0 0 0 0 -0.16" size="0.014" mass="0.2"/>
            <geom name="fr_foot" class="foot" pos="0 0 -0.16"/>
          </body>
        </body>
      </body>
      <body name="hl_hip_link" pos="-0.15 0.11 0">
        <joint name="hl_hip_roll" axis="1 0 0" range="-35 35"/>
        <geom name="hl_hip_link" type="cylinder" fromto="-0.025 0 0 0.025 0 0" size="0.025" mass="0.1"/>
        <body name="hl_thigh" pos="0 0 0">
          <joint name="hl_hip" range="-90 90"/>
          <geom name="hl_thigh" type="capsule" fromto="0 0 0 0 0 -0.16" size="0.02" mass="0.5"/>
          <body name="hl_shank" pos="0 0 -0.16">
            <joint name="hl_knee" range="-150 -5"/>
            <geom name="hl_shank" type="capsule" fromto="0 0 0 0 0 -0.16" size="0.014" mass="0.2"/>
            <geom name="hl_foot" class="foot" pos="0 0 -0.16"/>
          </body>
        </body>
      </body>
      <body name="hr_hip_link" pos="-0.15 -0.11 0">
        <joint name="hr_hip_roll" axis="1 0 0" range="-35 35"/>
        <geom name="hr_hip_link" type="cylinder" fromto="-0.025 0 0 0.025 0 0" size="0.025" mass="0.1"/>
        <body name="hr_thigh" pos="0 0 0">
          <joint name="hr_hip" range="-90 90"/>
          <geom name="hr_thigh" type="capsule" fromto="0 0 0 0 0 -0.16" size="0.02" mass="0.5"/>
          <body name="hr_shank" pos="0 0 -0.16">
            <joint name="hr_knee" range="-150 -5"/>
            <geom name="hr_shank" type="capsule" fromto="0 0 0 0 0 -0.16" size="0.014" mass="0.2"/>
            <geom name="hr_foot" class="foot" pos="0 0 -0.16"/>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <actuator>
    <motor name="hr_knee" joint="hr_knee"/>
    <motor name="fl_hip" joint="fl_hip"/>
    <motor name="hl_hip_roll" joint="hl_hip_roll"/>
    <motor name="hl_knee" joint="hl_knee"/>
    <motor name="fr_hip" joint="fr_hip"/>
    <motor name="fr_hip_roll" joint="fr_hip_roll"/>
    <motor name="fl_knee" joint="fl_knee"/>
    <motor name="hr_hip" joint="hr_hip"/>
    <motor name="fl_hip_roll" joint="fl_hip_roll"/>
    <motor name="fr_knee" joint="fr_knee"/>
    <motor name="hl_hip" joint="hl_hip"/>
    <motor name="hr_hip_roll" joint="hr_hip_roll"/>
  </actuator>
</mujoco>
