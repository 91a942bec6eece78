<!-- The only contacts of the task (docs/design.md §2): pads/palm <-> cube, cube <-> support, fingertips <-> support.
     The support is a plane at the dock-top height in both scenes, so contact dynamics are identical.
     Grasp contacts are stiffer (solref 0.01, solimp 0.95/0.99): with MuJoCo's defaults a held cube
     creeps down the pads at ~1.7 mm/s, with these at ~0.7 mm/s (scripted controller, 30 s holds).
     Elliptic cones creep less (~0.35 mm/s), but in one CPU run (seed 0) SAC had not learned the
     grasp with them after 128k steps, where with pyramidal cones it reached 97% in 96k. -->
<mujoco>
  <contact>
    <pair name="pad_left_cube" solref="0.01 1" solimp="0.95 0.99 0.001" geom1="pad_left" geom2="cube" condim="3" friction="1 1 0.005 0.0001 0.0001"/>
    <pair name="pad_right_cube" solref="0.01 1" solimp="0.95 0.99 0.001" geom1="pad_right" geom2="cube" condim="3" friction="1 1 0.005 0.0001 0.0001"/>
    <pair name="palm_cube" solref="0.01 1" solimp="0.95 0.99 0.001" geom1="palm" geom2="cube" condim="3" friction="1 1 0.005 0.0001 0.0001"/>
    <pair name="cube_support" geom1="support" geom2="cube" condim="3" friction="1 1 0.005 0.0001 0.0001"/>
    <pair name="tip_left_support" geom1="support" geom2="tip_left" condim="3" friction="1 1 0.005 0.0001 0.0001"/>
    <pair name="tip_right_support" geom1="support" geom2="tip_right" condim="3" friction="1 1 0.005 0.0001 0.0001"/>
  </contact>
</mujoco>
