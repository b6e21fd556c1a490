<!-- Trossen/Interbotix ReactorX-150 (RX150): 5-DOF arm plus a two-finger gripper.
     Written by hand from the Interbotix V2 URDF numbers; see README.md (model card) in this folder. -->
<mujoco model="rx150">
  <compiler angle="radian" autolimits="true"/>

  <option integrator="implicitfast" timestep="0.002" cone="elliptic" impratio="10"/>

  <default>
    <default class="rx150">
      <!-- URDF <dynamics damping="0.1" friction="0.1">; armature is the servo rotor reflected
           through its gearbox (model card, "Servos"). -->
      <joint axis="0 1 0" damping="0.1" frictionloss="0.1" armature="0.012"/>
      <!-- Position servo: kp 50 N m/rad, critically damped (kv derived by MuJoCo from dampratio). -->
      <position kp="50" dampratio="1" inheritrange="1"/>
      <default class="xm430">
        <position forcerange="-4.1 4.1"/>
      </default>
      <default class="xl430">
        <joint armature="0.004"/>
        <position forcerange="-1.5 1.5"/>
      </default>
      <default class="finger">
        <joint type="slide" damping="1" frictionloss="0.01" armature="0.01"/>
        <position kp="300" dampratio="1" forcerange="-10 10"/>
      </default>
      <default class="visual">
        <geom contype="0" conaffinity="0" group="2" density="0" material="black"/>
      </default>
      <!-- Arm geoms collide with the floor (and scene objects) but not with each other: the joint
           limits keep the real arm clear of itself. -->
      <default class="collision">
        <geom contype="2" conaffinity="1" group="3" density="0" condim="3" friction="1 0.005 0.0001"/>
        <!-- The hand (wrist, gripper, finger bar, fingers) also touches scene objects (contype 4). -->
        <default class="hand">
          <geom conaffinity="5"/>
          <default class="finger_pad">
            <geom condim="4" solref="0.01 1" solimp="0.9 0.95 0.001"/>
          </default>
        </default>
      </default>
    </default>
  </default>

  <asset>
    <material name="black" rgba="0.12 0.12 0.12 1"/>
    <material name="grey" rgba="0.45 0.45 0.48 1"/>
    <material name="servo" rgba="0.2 0.2 0.22 1"/>
  </asset>

  <worldbody>
    <body name="base_link" childclass="rx150">
      <inertial pos="-0.0354501 -0.00335813 0.0253418" mass="0.766135"
        fullinertia="1.357e-3 3.354e-3 4.111e-3 1.247e-4 -2.102e-4 1.105e-5"/>
      <geom name="base_plate" class="visual" type="box" pos="-0.0478 0 0.004" size="0.124 0.0765 0.004" material="grey"/>
      <geom name="base_tower" class="visual" type="box" pos="0 0 0.0325" size="0.0465 0.0465 0.0325"/>
      <geom class="collision" type="box" pos="-0.0478 0 0.0325" size="0.124 0.0765 0.0325"/>
      <body name="shoulder_link" pos="0 0 0.06566">
        <inertial pos="-0.000127549 -0.000184747 0.0079473" mass="0.257774"
          fullinertia="2.226e-4 2.195e-4 2.898e-4 4.5e-9 -1.746e-7 1.0964e-6"/>
        <joint name="waist" axis="0 0 1" range="-3.1415826536 3.1415826536"/>
        <geom class="visual" type="cylinder" pos="0 0 0.0233" size="0.0635 0.0263"/>
        <geom class="collision" type="cylinder" pos="0 0 0.0233" size="0.0635 0.0263"/>
        <body name="upper_arm_link" pos="0 0 0.03891">
          <inertial pos="0.0125618 -0.000124017 0.106762" mass="0.283759"
            fullinertia="7.957e-4 8.609e-4 1.568e-4 9.758e-7 -1.518e-4 1.5061e-6"/>
          <joint name="shoulder" range="-1.8500490071 1.7453292520"/>
          <geom class="visual" type="capsule" fromto="0 0 0 0.05 0 0.15" size="0.023"/>
          <geom class="visual" type="cylinder" fromto="0 -0.024 0 0 0.024 0" size="0.02" material="servo"/>
          <geom class="collision" type="capsule" fromto="0 0 0 0.05 0 0.15" size="0.023"/>
          <body name="forearm_link" pos="0.05 0 0.15">
            <inertial pos="0.08509 0.000404824 0" mass="0.23568"
              fullinertia="6.242e-5 4.693e-4 4.895e-4 1.355e-6 0 0"/>
            <joint name="elbow" range="-1.7802358370 1.6580627894"/>
            <geom class="visual" type="capsule" fromto="0 0 0 0.15 0 0" size="0.0185"/>
            <geom class="visual" type="cylinder" fromto="0 -0.023 0 0 0.023 0" size="0.02" material="servo"/>
            <geom class="collision" type="capsule" fromto="0 0 0 0.15 0 0" size="0.0185"/>
            <body name="wrist_link" pos="0.15 0 0">
              <inertial pos="0.04236 -1.0411e-5 0.010577" mass="0.084957"
                fullinertia="2.822e-5 3.082e-5 3.152e-5 -1.91e-8 -2.5481e-6 2.3e-9"/>
              <joint name="wrist_angle" class="xl430" range="-1.7453292520 2.1467549800"/>
              <geom class="visual" type="box" pos="0.0308 0 0.0077" size="0.0342 0.022 0.0277"/>
              <geom class="hand" type="box" pos="0.0308 0 0.0077" size="0.0342 0.022 0.0277"/>
              <body name="gripper_link" pos="0.065 0 0">
                <inertial pos="0.02163 0 0.01141" mass="0.072885"
                  fullinertia="1.836e-5 2.537e-5 1.674e-5 0 -4.34e-7 0"/>
                <joint name="wrist_rotate" class="xl430" axis="1 0 0" range="-3.1415826536 3.1415826536"/>
                <geom class="visual" type="box" pos="0.0215 0 0.0077" size="0.0215 0.02 0.0277" material="servo"/>
                <geom class="hand" type="box" pos="0.0215 0 0.0077" size="0.0215 0.02 0.0277"/>
                <!-- The gripper servo horn (URDF joint "gripper") is not simulated: the finger
                     actuator stands for the horn-and-crank drive. Its mass is kept. -->
                <body name="gripper_prop_link" pos="0.0485 0 0">
                  <inertial pos="0.000846 -1.933e-6 4.2e-5" mass="0.00434"
                    fullinertia="1.1156e-6 5.923e-7 5.743e-7 0 4e-10 3.195e-7"/>
                  <geom class="visual" type="cylinder" fromto="0 0 0 0.004 0 0" size="0.011" material="grey"/>
                </body>
                <body name="gripper_bar_link" pos="0.043 0 0">
                  <inertial pos="0.009687 5.66e-7 0.004962" mass="0.034199"
                    fullinertia="2.843e-5 7.4125e-6 2.86e-5 8e-10 1.3889e-6 -6e-10"/>
                  <geom class="visual" type="box" pos="0.014 0 0.0107" size="0.014 0.0517 0.0247"/>
                  <geom class="hand" type="box" pos="0.014 0 0.0107" size="0.014 0.0517 0.0247"/>
                  <!-- ee_gripper_link: fingers_link (0.023) + 0.027575, the Interbotix end effector. -->
                  <site name="ee_gripper" pos="0.050575 0 0" size="0.004" rgba="1 0.3 0.1 1" group="4"/>
                  <body name="left_finger_link" pos="0.023 0 0">
                    <inertial pos="0.013816 0 0" mass="0.016246"
                      fullinertia="1.5506e-6 4.731e-6 3.7467e-6 4.56e-7 0 0"/>
                    <joint name="left_finger" class="finger" range="0.015 0.037"/>
                    <geom class="visual" type="box" pos="0.0156 -0.003 0" size="0.0277 0.008 0.0145" material="grey"/>
                    <geom class="finger_pad" type="box" pos="0.0156 -0.003 0" size="0.0277 0.008 0.0145"/>
                  </body>
                  <body name="right_finger_link" pos="0.023 0 0">
                    <inertial pos="0.013816 0 0" mass="0.016246"
                      fullinertia="1.5506e-6 4.731e-6 3.7467e-6 4.56e-7 0 0"/>
                    <joint name="right_finger" class="finger" range="-0.037 -0.015"/>
                    <geom class="visual" type="box" pos="0.0156 0.003 0" size="0.0277 0.008 0.0145" material="grey"/>
                    <geom class="finger_pad" type="box" pos="0.0156 0.003 0" size="0.0277 0.008 0.0145"/>
                  </body>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <equality>
    <!-- URDF mimic: right_finger = -left_finger. -->
    <joint joint1="right_finger" joint2="left_finger" polycoef="0 -1 0 0 0" solref="0.005 1"/>
  </equality>

  <actuator>
    <position class="xm430" name="waist" joint="waist"/>
    <position class="xm430" name="shoulder" joint="shoulder"/>
    <position class="xm430" name="elbow" joint="elbow"/>
    <position class="xl430" name="wrist_angle" joint="wrist_angle"/>
    <position class="xl430" name="wrist_rotate" joint="wrist_rotate"/>
    <position class="finger" name="gripper" joint="left_finger"/>
  </actuator>

  <keyframe>
    <!-- qpos: waist shoulder elbow wrist_angle wrist_rotate left_finger right_finger.
         Gripper at the SRDF "Home" opening (0.0195 m per finger). -->
    <key name="home" qpos="0 0 0 0 0 0.0195 -0.0195" ctrl="0 0 0 0 0 0.0195"/>
    <key name="sleep" qpos="0 -1.80 1.55 0.8 0 0.0195 -0.0195" ctrl="0 -1.80 1.55 0.8 0 0.0195"/>
    <key name="upright" qpos="0 0 -1.5708 0 0 0.0195 -0.0195" ctrl="0 0 -1.5708 0 0 0.0195"/>
  </keyframe>
</mujoco>
