<!-- The only contacts of the task (DESIGN §2): pads/palm <-> cube, cube <-> support, fingertips <-> support.
     The support is a plane at the dock-top height in both scenes, so contact dynamics are identical. -->
<mujoco>
  <contact>
    <pair name="pad_left_cube" geom1="pad_left" geom2="cube" condim="3" friction="1 1 0.005 0.0001 0.0001"/>
    <pair name="pad_right_cube" geom1="pad_right" geom2="cube" condim="3" friction="1 1 0.005 0.0001 0.0001"/>
    <pair name="palm_cube" geom1="palm" geom2="cube" condim="3" friction="1 1 0.005 0.0001 0.0001"/>
    <pair name="cube_support" geom1="support" geom2="cube" condim="3" friction="1 1 0.005 0.0001 0.0001"/>
    <pair name="tip_left_support" geom1="support" geom2="tip_left" condim="3" friction="1 1 0.005 0.0001 0.0001"/>
    <pair name="tip_right_support" geom1="support" geom2="tip_right" condim="3" friction="1 1 0.005 0.0001 0.0001"/>
  </contact>
</mujoco>
