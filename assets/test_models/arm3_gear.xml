<!--
  A fixed-base 3-link arm written for this project (bring-your-robot tests) in the style of third-party
  models, to test that a model runs as its author wrote it: angles in degrees, motors with a
  gear of 10 and a ctrlrange of +-3 (so +-30 N m at the joint), listed in another order than
  the joints, the links' geoms in a default class "visual" (no collisions, each geom carries
  its link's mass: no <inertial>), no keyframe (the start posture is a scene's initial_q or
  qpos0), no sites on the links but the tip, no touch sensors, no wbmc custom data.
  Frames: x forward, y left, z up; at q = 0 the arm points straight up, each hinge turns
  about y.
-->
<mujoco model="arm3_gear">
  <compiler angle="degree" autolimits="true"/>
  <option timestep="0.001" integrator="implicitfast"/>

  <default>
    <joint type="hinge" axis="0 1 0" armature="0.01" damping="0.2"/>
    <default class="visual">
      <geom contype="0" conaffinity="0" rgba="0.62 0.78 0.90 1"/>
    </default>
  </default>

  <worldbody>
    <geom name="floor" type="plane" size="1 1 0.1" contype="0" conaffinity="0"/>
    <body name="pedestal" pos="0 0 0.5">
      <geom name="pedestal" class="visual" type="cylinder" size="0.05 0.05" mass="2"/>
      <body name="upper" pos="0 0 0.05">
        <joint name="shoulder" range="-150 150"/>
        <geom name="upper" class="visual" type="capsule" fromto="0 0 0 0 0 0.3" size="0.03"
              mass="1.0"/>
        <body name="fore" pos="0 0 0.3">
          <joint name="elbow" range="-160 160"/>
          <geom name="fore" class="visual" type="capsule" fromto="0 0 0 0 0 0.25" size="0.025"
                mass="0.8"/>
          <body name="hand" pos="0 0 0.25">
            <joint name="wrist" range="-120 120"/>
            <geom name="hand" class="visual" type="box" pos="0 0 0.05" size="0.02 0.03 0.05"
                  mass="0.4"/>
            <site name="tip" pos="0 0 0.1" size="0.01"/>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <actuator>
    <motor name="wrist_motor" joint="wrist" gear="10" ctrlrange="-3 3"/>
    <motor name="shoulder_motor" joint="shoulder" gear="10" ctrlrange="-3 3"/>
    <motor name="elbow_motor" joint="elbow" gear="10" ctrlrange="-3 3"/>
  </actuator>
</mujoco>
