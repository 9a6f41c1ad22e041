<!--
  COMAN, 29 dofs (free-floating Waist + 23 revolute joints), written for this project.
  Masses, centres of mass, inertia tensors, joint origins, axes and limits are the figures
  of the public COMAN description (ADVRHumanoids/iit-coman-ros-pkg, BSD-3-Clause); see
  README.md next to this file. Geometry (capsules, boxes), contact, actuator and solver
  settings are the project's own. Frames: x forward, y left, z up; all link frames are
  parallel to the Waist frame at q = 0.
-->
<mujoco model="coman">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.001" integrator="implicitfast" cone="elliptic" impratio="10"/>
  <size memory="8M"/>

  <visual>
    <headlight ambient="0.4 0.4 0.4" diffuse="0.6 0.6 0.6"/>
    <global offwidth="1280" offheight="960"/>
  </visual>

  <asset>
    <texture name="grid" type="2d" builtin="checker" rgb1="0.82 0.84 0.86" rgb2="0.72 0.74 0.77"
             width="512" height="512"/>
    <material name="floor" texture="grid" texrepeat="8 8" reflectance="0.05"/>
    <material name="shell" rgba="0.62 0.78 0.90 1"/>
    <material name="dark" rgba="0.22 0.24 0.27 1"/>
    <material name="joint" rgba="0.40 0.44 0.48 1"/>
    <material name="sole" rgba="0.15 0.16 0.18 1"/>
  </asset>

  <default>
    <!-- armature: reflected rotor inertia of COMAN's harmonic-drive joints (project's choice) -->
    <joint type="hinge" armature="0.01" damping="0.5" limited="true"/>
    <!-- robot geoms touch the floor only (contype 2 vs floor conaffinity 2), never each other -->
    <geom contype="2" conaffinity="0" condim="3" friction="1.0 0.02 0.002" material="shell"
          solref="0.004 1" solimp="0.95 0.99 0.001"/>
    <motor ctrllimited="true" ctrlrange="-50 50"/>
    <site size="0.012" rgba="1 0.3 0.2 0.6" group="4"/>
    <default class="visual">
      <geom contype="0" conaffinity="0"/>
    </default>
    <default class="foot">
      <geom type="box" size="0.1 0.05 0.01" material="sole" condim="3" priority="1"
            friction="1.0 0.02 0.002"/>
    </default>
  </default>

  <worldbody>
    <light name="sun" pos="1.5 -1.0 3.0" dir="-0.45 0.3 -1" directional="true" castshadow="true"/>
    <geom name="floor" type="plane" size="0 0 0.05" material="floor" contype="1" conaffinity="2"
          condim="3" friction="1.0 0.02 0.002"/>

    <body name="Waist" pos="0 0 0.52">
      <freejoint name="root"/>
      <inertial pos="-0.026391145 -5.8216364E-4 0.052632312" mass="1.8008695"
                fullinertia="0.0051032982 0.006241636 0.0024517762 -5.7170981E-5 0.0016920543 1.7225949E-5"/>
      <geom name="pelvis" type="box" pos="-0.025 0 0.045" size="0.055 0.085 0.045"/>
      <geom name="hip_bar" type="capsule" fromto="0 -0.075 0 0 0.075 0" size="0.035" material="joint"/>

      <!-- waist: lateral (tilted axis), sagittal, yaw -->
      <body name="DWL" pos="0.020281504 0 0.11912053">
        <joint name="WaistLat" axis="0.93969262078 0 0.34202014332" range="-0.5236 0.5235"/>
        <inertial pos="4.2999707E-4 -0.0097650317 0.033011157" mass="0.54588774"
                  fullinertia="9.7126578E-4 7.4686706E-4 6.2196235E-4 -7.2101244E-7 1.1440119E-6 -1.7450917E-4"/>
        <geom name="waist_lat" type="capsule" fromto="-0.03 0 0 0.03 0 0" size="0.035" material="joint"/>
        <body name="DWS">
          <joint name="WaistSag" axis="0 1 0" range="-0.3491 0.8727"/>
          <inertial pos="-0.0021273416 0.0033575235 -0.0010076896" mass="0.75398402"
                    fullinertia="3.4093348E-4 3.9581916E-4 3.7449753E-4 -6.2120042E-6 -1.3863473E-6 1.443019E-6"/>
          <geom name="waist_sag" type="capsule" fromto="0 -0.04 0.01 0 0.04 0.01" size="0.03" material="joint"/>
          <body name="DWYTorso" pos="0 0 0.04749999">
            <joint name="WaistYaw" axis="0 0 1" range="-1.3963 1.3962"/>
            <inertial pos="-0.0358501 1.8286043E-5 0.117557148" mass="6.3617175"
                      fullinertia="0.034089342 0.030117357 0.025296582 -9.8308572E-6 -7.5649290E-4 6.2443771E-6"/>
            <geom name="chest" type="box" pos="-0.035 0 0.11" size="0.065 0.095 0.085"/>
            <geom name="shoulder_bar" type="capsule" fromto="-0.015 -0.085 0.158 -0.015 0.085 0.158" size="0.035"/>
            <geom name="backpack" type="box" pos="-0.105 0 0.09" size="0.02 0.07 0.07" material="dark"/>
            <geom name="neck" class="visual" type="cylinder" pos="-0.02 0 0.2" size="0.022 0.025" material="joint"/>
            <geom name="head" class="visual" type="sphere" pos="-0.015 0 0.27" size="0.065"/>
            <geom name="visor" class="visual" type="box" pos="0.035 0 0.275" size="0.02 0.05 0.022" material="dark"/>
            <site name="torso" pos="-0.014976504 0 0.15770847"/>

            <!-- right arm -->
            <body name="RShp" pos="-0.014976504 -0.0825 0.15770847">
              <joint name="RShSag" axis="0 1 0" range="-3.4034 1.6581"/>
              <inertial pos="0.0099500565 -0.038682024 1.6446924E-4" mass="0.56782202"
                        fullinertia="7.8337456E-4 6.3399921E-4 0.001008054 1.9035768E-4 -3.0037676E-6 4.3840774E-6"/>
              <geom name="r_shoulder" type="capsule" fromto="0 -0.01 0 0 -0.06 0" size="0.032" material="joint"/>
              <body name="RShr" pos="0 -0.0733 0">
                <joint name="RShLat" axis="1 0 0" range="-2.094 0.31415"/>
                <inertial pos="-0.0038936743 2.2022151E-6 -0.0048616005" mass="0.77683752"
                          fullinertia="4.5812904E-4 4.3089204E-4 3.4174855E-4 -2.4111086E-7 9.2521185E-6 -4.7216950E-7"/>
                <geom name="r_shoulder_roll" type="sphere" size="0.035" material="joint"/>
                <body name="RShy" pos="0 0 -0.04480847">
                  <joint name="RShYaw" axis="0 0 1" range="-1.5708 1.5708"/>
                  <inertial pos="0.0022714213 -0.0071091517 -0.057455221" mass="1.0462304"
                            fullinertia="0.0030934574 0.0029181573 8.0830389E-4 6.6702837E-5 3.0222291E-4 -5.2663661E-4"/>
                  <geom name="r_upper_arm" type="capsule" fromto="0 0 -0.01 0.012 0 -0.12" size="0.03"/>
                  <body name="RElb" pos="0.015 0 -0.13519153">
                    <joint name="RElbj" axis="0 1 0" range="-2.3562 0"/>
                    <inertial pos="-6.5553403E-4 -9.3464748E-4 -9.3101289E-4" mass="0.63306933"
                              fullinertia="2.2599075E-4 2.7781302E-4 2.1878992E-4 -2.6376470E-7 -9.8007285E-6 -2.0435288E-6"/>
                    <geom name="r_elbow" type="capsule" fromto="0 -0.025 0 0 0.025 0" size="0.027" material="joint"/>
                    <geom name="r_forearm" type="capsule" fromto="-0.005 0 -0.02 -0.015 0 -0.19" size="0.025"/>
                    <geom name="r_hand" type="sphere" pos="-0.015 0 -0.215" size="0.03" material="dark"/>
                    <site name="r_wrist" pos="-0.015 0 -0.22"/>
                    <body name="RForearm" pos="-0.015 0 -0.05">
                      <inertial pos="0 0 -0.085" mass="0.263" fullinertia="6.913E-4 6.913E-4 4.0425E-5 0 0 0"/>
                    </body>
                  </body>
                </body>
              </body>
            </body>

            <!-- left arm -->
            <body name="LShp" pos="-0.014976504 0.0825 0.15770847">
              <joint name="LShSag" axis="0 1 0" range="-3.4034 1.6581"/>
              <inertial pos="0.0099500565 0.038682024 1.6446924E-4" mass="0.56782202"
                        fullinertia="7.8337456E-4 6.3399921E-4 0.001008054 -1.9035768E-4 -3.0037676E-6 -4.3840774E-6"/>
              <geom name="l_shoulder" type="capsule" fromto="0 0.01 0 0 0.06 0" size="0.032" material="joint"/>
              <body name="LShr" pos="0 0.0733 0">
                <joint name="LShLat" axis="1 0 0" range="-0.31415 2.094"/>
                <inertial pos="-0.0038936743 -2.2022151E-6 -0.0048616005" mass="0.77683752"
                          fullinertia="4.5812904E-4 4.3089204E-4 3.4174855E-4 2.4111086E-7 9.2521185E-6 4.721695E-7"/>
                <geom name="l_shoulder_roll" type="sphere" size="0.035" material="joint"/>
                <body name="LShy" pos="0 0 -0.04480847">
                  <joint name="LShYaw" axis="0 0 1" range="-1.5708 1.5708"/>
                  <inertial pos="0.0022714213 0.0071091517 -0.057455221" mass="1.0462304"
                            fullinertia="0.0030934574 0.0029181573 8.0830389E-4 -6.6702837E-5 3.0222291E-4 5.2663661E-4"/>
                  <geom name="l_upper_arm" type="capsule" fromto="0 0 -0.01 0.012 0 -0.12" size="0.03"/>
                  <body name="LElb" pos="0.015 0 -0.13519153">
                    <joint name="LElbj" axis="0 1 0" range="-2.3562 0"/>
                    <inertial pos="-6.5553403E-4 9.3464748E-4 -9.3101289E-4" mass="0.63306933"
                              fullinertia="2.2599075E-4 2.7781302E-4 2.1878992E-4 2.6376470E-7 -9.8007285E-6 2.0435288E-6"/>
                    <geom name="l_elbow" type="capsule" fromto="0 -0.025 0 0 0.025 0" size="0.027" material="joint"/>
                    <geom name="l_forearm" type="capsule" fromto="-0.005 0 -0.02 -0.015 0 -0.19" size="0.025"/>
                    <geom name="l_hand" type="sphere" pos="-0.015 0 -0.215" size="0.03" material="dark"/>
                    <site name="l_wrist" pos="-0.015 0 -0.22"/>
                    <body name="LForearm" pos="-0.015 0 -0.05">
                      <inertial pos="0 0 -0.085" mass="0.263" fullinertia="6.913E-4 6.913E-4 4.0425E-5 0 0 0"/>
                    </body>
                  </body>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>

      <!-- right leg -->
      <body name="RHipMot" pos="0 -0.023 0">
        <joint name="RHipSag" axis="0 1 0" range="-1.9199 0.7854"/>
        <inertial pos="-3.269678E-4 -0.023587321 -2.6496509E-4" mass="0.89258227"
                  fullinertia="4.7672294E-4 5.458038E-4 5.126859E-4 -3.9936567E-6 -2.4802574E-6 -3.3389575E-6"/>
        <geom name="r_hip_sag" type="capsule" fromto="0 -0.015 0 0 -0.04 0" size="0.035" material="joint"/>
        <body name="RThighUpLeg" pos="0 -0.0496 0">
          <joint name="RHipLat" axis="1 0 0" range="-1.0472 0.4363"/>
          <inertial pos="0.0012591632 -0.016896372 -0.058903336" mass="1.0246101"
                    fullinertia="9.165719E-4 0.00104849584 6.8637197E-4 -1.4449904E-6 -1.6685011E-5 2.5492874E-5"/>
          <geom name="r_hip_lat" type="capsule" fromto="-0.03 0 0 0.03 0 0" size="0.03" material="joint"/>
          <geom name="r_thigh_up" type="capsule" fromto="0 0 -0.02 0 0 -0.095" size="0.04"/>
          <body name="RThighLowLeg" pos="0 0 -0.1024">
            <joint name="RHipYaw" axis="0 0 1" range="-0.8727 0.8727"/>
            <inertial pos="9.8720058E-4 6.7037262E-4 -0.075716843" mass="1.7001134"
                      fullinertia="0.0038979546 0.0039360845 9.0218711E-4 1.7802399E-6 2.6403262E-5 4.522711E-5"/>
            <geom name="r_thigh_low" type="capsule" fromto="0 0 -0.005 0 0 -0.1" size="0.042"/>
            <body name="RLowLeg" pos="0 0 -0.1234">
              <joint name="RKneeSag" axis="0 1 0" range="-0.1745 1.9199"/>
              <inertial pos="0.0024612666 -0.0053099614 -0.08598948" mass="1.4098179"
                        fullinertia="0.0040604004 0.004005652855 0.0012414054 1.1227206E-5 1.2260973E-5 5.1899176E-4"/>
              <geom name="r_knee" type="capsule" fromto="0 -0.03 0 0 0.03 0" size="0.033" material="joint"/>
              <geom name="r_shin" type="capsule" fromto="0 0 -0.02 0 0 -0.175" size="0.036"/>
              <body name="RFootmot" pos="0 0 -0.201">
                <joint name="RAnkLat" axis="1 0 0" range="-0.6109 0.6109"/>
                <inertial pos="8.8067281E-4 -9.2224881E-4 2.3038476E-4" mass="0.72992131"
                          fullinertia="3.2034425E-4 3.6584358E-4 3.6065156E-4 7.6346303E-6 2.5430158E-7 -3.6889276E-6"/>
                <geom name="r_ankle_lat" type="capsule" fromto="-0.025 0 0 0.025 0 0" size="0.028" material="joint"/>
                <body name="RFoot">
                  <joint name="RAnkSag" axis="0 1 0" range="-1.2217 1.2217"/>
                  <inertial pos="0.00969210464 -0.0090460227 -0.043062308" mass="0.66646684"
                            fullinertia="0.0012944808 0.0015851846 0.0013326766 -9.2387693E-5 2.0080105E-4 2.7599327E-4"/>
                  <geom name="r_ankle_block" type="box" pos="0.01 0 -0.045" size="0.04 0.035 0.035"/>
                  <geom name="r_foot" class="foot" pos="0.03 0 -0.08"/>
                  <site name="r_sole" pos="0 0 -0.09"/>
                  <!-- touch sensor volume: the sole and 1 cm below it -->
                  <site name="r_foot_touch" type="box" pos="0.03 0 -0.09" size="0.105 0.055 0.012"/>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>

      <!-- left leg -->
      <body name="LHipMot" pos="0 0.023 0">
        <joint name="LHipSag" axis="0 1 0" range="-1.9199 0.7854"/>
        <inertial pos="-3.269678E-4 0.023587321 -2.6496509E-4" mass="0.89258227"
                  fullinertia="4.7672294E-4 5.458038E-4 5.126859E-4 3.9936567E-6 -2.4802574E-6 3.3389575E-6"/>
        <geom name="l_hip_sag" type="capsule" fromto="0 0.015 0 0 0.04 0" size="0.035" material="joint"/>
        <body name="LThighUpLeg" pos="0 0.0496 0">
          <joint name="LHipLat" axis="1 0 0" range="-0.4363 1.0472"/>
          <inertial pos="0.0012591632 0.016896372 -0.058903336" mass="1.0246101"
                    fullinertia="9.165719E-4 0.00104849584 6.8637197E-4 1.4449904E-6 -1.6685011E-5 -2.5492874E-5"/>
          <geom name="l_hip_lat" type="capsule" fromto="-0.03 0 0 0.03 0 0" size="0.03" material="joint"/>
          <geom name="l_thigh_up" type="capsule" fromto="0 0 -0.02 0 0 -0.095" size="0.04"/>
          <body name="LThighLowLeg" pos="0 0 -0.1024">
            <joint name="LHipYaw" axis="0 0 1" range="-0.8727 0.8727"/>
            <inertial pos="9.8720058E-4 -6.7037262E-4 -0.075716843" mass="1.7001134"
                      fullinertia="0.0038979546 0.0039360845 9.0218711E-4 -1.7802399E-6 2.6403262E-5 -4.522711E-5"/>
            <geom name="l_thigh_low" type="capsule" fromto="0 0 -0.005 0 0 -0.1" size="0.042"/>
            <body name="LLowLeg" pos="0 0 -0.1234">
              <joint name="LKneeSag" axis="0 1 0" range="-0.1745 1.9199"/>
              <inertial pos="0.0024612666 0.0053099614 -0.085989484" mass="1.4098179"
                        fullinertia="0.0040604004 0.004005652855 0.0012414054 -1.1227206E-5 1.2260973E-5 -5.1899176E-4"/>
              <geom name="l_knee" type="capsule" fromto="0 -0.03 0 0 0.03 0" size="0.033" material="joint"/>
              <geom name="l_shin" type="capsule" fromto="0 0 -0.02 0 0 -0.175" size="0.036"/>
              <body name="LFootmot" pos="0 0 -0.201">
                <joint name="LAnkLat" axis="1 0 0" range="-0.6109 0.6109"/>
                <inertial pos="8.8067281E-4 9.2224881E-4 2.3038476E-4" mass="0.72992131"
                          fullinertia="3.2034425E-4 3.6584358E-4 3.6065156E-4 -7.6346303E-6 2.5430158E-7 3.6889276E-6"/>
                <geom name="l_ankle_lat" type="capsule" fromto="-0.025 0 0 0.025 0 0" size="0.028" material="joint"/>
                <body name="LFoot">
                  <joint name="LAnkSag" axis="0 1 0" range="-1.2217 1.2217"/>
                  <inertial pos="0.0096921046 0.0090460227 -0.043062308" mass="0.66646684"
                            fullinertia="0.0012944808 0.0015851846 0.0013326766 9.2387693E-5 2.0080105E-4 -2.7599327E-4"/>
                  <geom name="l_ankle_block" type="box" pos="0.01 0 -0.045" size="0.04 0.035 0.035"/>
                  <geom name="l_foot" class="foot" pos="0.03 0 -0.08"/>
                  <site name="l_sole" pos="0 0 -0.09"/>
                  <!-- touch sensor volume: the sole and 1 cm below it -->
                  <site name="l_foot_touch" type="box" pos="0.03 0 -0.09" size="0.105 0.055 0.012"/>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <!-- What the code knows about COMAN beyond its dynamics (wbmc.model.model_data): the
       joints the figures study (the right knee, Sec. III; the waist when only it is under
       the WBMC, Sec. IV), the soles that may be supports and each sole's foot geom, the
       hands that carry end effectors and what a page calls them, the body a push acts on,
       and the fall rule (the Waist below 0.30 m, stand: 0.51, bent knees: 0.46; or tilted
       more than 50 deg). -->
  <custom>
    <text name="wbmc:studied_joints" data="RKneeSag WaistSag"/>
    <text name="wbmc:feet" data="l_sole r_sole"/>
    <text name="wbmc:foot_geom:l_sole" data="l_foot"/>
    <text name="wbmc:foot_geom:r_sole" data="r_foot"/>
    <text name="wbmc:hands" data="l_wrist r_wrist"/>
    <text name="wbmc:label:l_wrist" data="left hand"/>
    <text name="wbmc:label:r_wrist" data="right hand"/>
    <text name="wbmc:push_body" data="DWYTorso"/>
    <numeric name="wbmc:fall_height_m" data="0.30"/>
    <numeric name="wbmc:fall_tilt_deg" data="50"/>
  </custom>

  <!-- qpos: Waist position, quaternion (w x y z), then joints in tree order:
       WaistLat WaistSag WaistYaw | RShSag RShLat RShYaw RElbj | LShSag LShLat LShYaw LElbj |
       RHipSag RHipLat RHipYaw RKneeSag RAnkLat RAnkSag | LHipSag ... LAnkSag.
       Base heights put the sole sites exactly on the floor (z = 0). -->
  <keyframe>
    <!-- stand: legs nearly straight (knees 0.2 rad, just outside the 0.19 rad JLim threshold
         of the paper's Delta), feet flat, arms off their limits -->
    <key name="stand"
         qpos="0 0 0.514668 1 0 0 0  0 0 0  0.1 -0.2 0 -0.6  0.1 0.2 0 -0.6  -0.1 0 0 0.2 0 -0.1  -0.1 0 0 0.2 0 -0.1"/>
    <!-- bent_knees: the paper's Section III start, knees 1 rad, hips and ankles -0.5 rad -->
    <key name="bent_knees"
         qpos="0 0 0.464552 1 0 0 0  0 0 0  0.1 -0.2 0 -0.6  0.1 0.2 0 -0.6  -0.5 0 0 1 0 -0.5  -0.5 0 0 1 0 -0.5"/>
  </keyframe>

  <sensor>
    <!-- normal contact force on each sole [N]: which feet support the robot -->
    <touch name="l_foot_touch" site="l_foot_touch"/>
    <touch name="r_foot_touch" site="r_foot_touch"/>
  </sensor>

  <actuator>
    <motor name="RHipSag" joint="RHipSag"/>
    <motor name="RHipLat" joint="RHipLat"/>
    <motor name="RHipYaw" joint="RHipYaw"/>
    <motor name="RKneeSag" joint="RKneeSag"/>
    <motor name="RAnkLat" joint="RAnkLat"/>
    <motor name="RAnkSag" joint="RAnkSag"/>
    <motor name="LHipSag" joint="LHipSag"/>
    <motor name="LHipLat" joint="LHipLat"/>
    <motor name="LHipYaw" joint="LHipYaw"/>
    <motor name="LKneeSag" joint="LKneeSag"/>
    <motor name="LAnkLat" joint="LAnkLat"/>
    <motor name="LAnkSag" joint="LAnkSag"/>
    <motor name="WaistLat" joint="WaistLat"/>
    <motor name="WaistSag" joint="WaistSag"/>
    <motor name="WaistYaw" joint="WaistYaw"/>
    <motor name="RShSag" joint="RShSag"/>
    <motor name="RShLat" joint="RShLat"/>
    <motor name="RShYaw" joint="RShYaw"/>
    <motor name="RElbj" joint="RElbj"/>
    <motor name="LShSag" joint="LShSag"/>
    <motor name="LShLat" joint="LShLat"/>
    <motor name="LShYaw" joint="LShYaw"/>
    <motor name="LElbj" joint="LElbj"/>
  </actuator>
</mujoco>
