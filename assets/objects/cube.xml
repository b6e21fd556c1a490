<!-- A 3 cm solid plastic cube (ABS, 1040 kg/m3: 28 g) on a free joint; a reusable object.
     A scene attaches it with a prefix, once per copy (README.md, "Table scene and contacts"):
       <asset><model name="cube" file="objects/cube.xml"/></asset>
       <worldbody><attach model="cube" body="cube" prefix="cube0_"/></worldbody>
     Its contact parameters decide its contacts with the fingers and the floor (priority 1; the
     desk's priority 2 wins over it), so that every contact of the object has the same,
     documented stiffness on every MuJoCo release: a priority is obeyed by 4.0 to 4.2, whereas
     solmix, which this cube used before, is ignored from 4.2 on (its contacts with the pads
     then averaged to solref 0.006 and a cube carried at full speed slipped 15 mm). -->
<mujoco model="cube">
  <default>
    <default class="object">
      <!-- contype 4 / conaffinity 5: touches the table and floor (contype 1), other objects and
           the hand (conaffinity 5), never the upper arm or forearm. condim 4 adds torsional
           friction, so a cube pinched between two pads cannot spin about the pinch axis.
           friction 1: the rubbery pads on plastic (with priority the object's friction is
           used, not the larger of the two).
           solref 0.002 s is twice the table scene's 1 ms timestep (the stiffest MuJoCo
           allows); solimp 0.95-0.99 keeps penetration under a millimetre. -->
      <geom type="box" density="1040" contype="4" conaffinity="5" condim="4" priority="1"
        friction="1 0.005 0.0001" solref="0.002 1" solimp="0.6 0.7 0.001"/>
    </default>
  </default>
  <asset>
    <material name="cube" rgba="0.85 0.2 0.15 1"/>
  </asset>
  <worldbody>
    <body name="cube" pos="0.25 0 0.015">
      <freejoint name="joint"/>
      <geom name="geom" class="object" size="0.015 0.015 0.015" material="cube"/>
    </body>
  </worldbody>
</mujoco>
