<!-- The RX150 on a desk: the robot's base stands on the table top (z = 0 is both the base frame
     and the table surface, so DH positions and world positions are the same numbers), a 3 cm
     cube, and a target marker. See README.md, "Table scene and contacts". -->
<mujoco model="rx150 table scene">
  <include file="rx150.xml"/>

  <!-- 1 ms instead of the robot's 2 ms: a held object drifts in its grip at about
       (angular speed)^2 x radius x timestep (MuJoCo's contacts are velocity-level), 5 mm/s at
       2 ms for the waist at full speed. Halving the step halves it. Tasks use frame_skip 20. -->
  <option timestep="0.001"/>

  <statistic center="0.15 0 0.1" extent="0.6"/>

  <visual>
    <headlight diffuse="0.6 0.6 0.6" ambient="0.3 0.3 0.3" specular="0 0 0"/>
    <rgba haze="0.15 0.25 0.35 1"/>
    <global azimuth="140" elevation="-25" offwidth="1280" offheight="960"/>
  </visual>

  <asset>
    <texture type="skybox" builtin="gradient" rgb1="0.3 0.5 0.7" rgb2="0 0 0" width="512" height="3072"/>
    <texture type="2d" name="groundplane" builtin="checker" mark="edge" rgb1="0.2 0.3 0.4" rgb2="0.1 0.2 0.3"
      markrgb="0.8 0.8 0.8" width="300" height="300"/>
    <material name="groundplane" texture="groundplane" texuniform="true" texrepeat="5 5" reflectance="0.2"/>
    <material name="desk" rgba="0.72 0.62 0.5 1"/>
    <material name="desk_leg" rgba="0.3 0.3 0.32 1"/>
    <model name="cube" file="objects/cube.xml"/>
  </asset>

  <worldbody>
    <light pos="0 0 1.5" dir="0 0 -1" directional="true"/>
    <!-- A 75 cm desk (EN 527 / common office desks: 72-76 cm), 90 x 120 cm, 25 mm top. Its top
         collides like the floor of scene.xml (contype 1): with the whole arm and with objects.
         Laminate on plastic: friction 0.5. priority 2 (above the objects' 1): its own stiff
         solver parameters and friction decide every contact with it (an object pressed down by
         the arm sinks < 1 mm), whatever the object's. -->
    <geom name="table" type="box" pos="0.15 0 -0.0125" size="0.45 0.6 0.0125" material="desk"
      contype="1" conaffinity="1" condim="3" priority="2" friction="0.5 0.005 0.0001"
      solref="0.002 1" solimp="0.95 0.99 0.001"/>
    <geom name="table_leg_fl" type="box" pos="0.55 0.55 -0.3875" size="0.025 0.025 0.3625" material="desk_leg" contype="0" conaffinity="0"/>
    <geom name="table_leg_fr" type="box" pos="0.55 -0.55 -0.3875" size="0.025 0.025 0.3625" material="desk_leg" contype="0" conaffinity="0"/>
    <geom name="table_leg_bl" type="box" pos="-0.25 0.55 -0.3875" size="0.025 0.025 0.3625" material="desk_leg" contype="0" conaffinity="0"/>
    <geom name="table_leg_br" type="box" pos="-0.25 -0.55 -0.3875" size="0.025 0.025 0.3625" material="desk_leg" contype="0" conaffinity="0"/>
    <geom name="floor" size="0 0 0.05" type="plane" pos="0 0 -0.75" material="groundplane" contype="1" conaffinity="1"/>
    <camera name="front" pos="0.85 -0.65 0.45" xyaxes="0.6 0.8 0 -0.3 0.22 0.93" fovy="45"/>
    <camera name="side" pos="0.15 -0.9 0.25" xyaxes="1 0 0 0 0.25 1" fovy="45"/>
    <attach model="cube" body="cube" prefix="cube0_"/>
    <!-- Target marker: a mocap body (the task moves it through data.mocap_pos) with one site,
         so it is drawn but never collides. -->
    <body name="target" mocap="true" pos="0.25 0.1 0.1">
      <site name="target" type="sphere" size="0.012" rgba="0.1 0.8 0.2 0.45"/>
    </body>
  </worldbody>
</mujoco>
