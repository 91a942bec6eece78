<!-- The only contacts of the task (docs/design.md §2): pads/palm <-> cube, cube <-> support, fingertips <-> support.
     The support is a plane at the dock-top height in both scenes, so contact dynamics are identical.
     Grasp contacts agree with Coulomb friction: on the elliptic cone, with the warm start off
     (common.xml), solimp 0.95/0.995 reached within 0.3 mm of penetration and the friction rows
     damped at 350 /s (solreffriction), a held 1 kg cube creeps down the linked pads (oberon7.xml)
     at 0.145 mm/s in C MuJoCo (the pyramidal cone with solimp 0.95/0.99/1 mm before 0.11: 1.1 mm/s
     on the rigid pads) and is lost within 2% of the Coulomb bound at 0.2-5 Hz; a stiffer
     impedance (dmin 0.98-0.99 or a 0.1 mm width) creeps less but loses held cubes in MJX at
     mbzirc 2 (docs/physics_validation.md#grasp-contacts). -->
<mujoco>
  <contact>
    <pair name="pad_left_cube" solref="0.01 1" solimp="0.95 0.995 0.0003" solreffriction="-10000 -350" geom1="pad_left" geom2="cube" condim="3" friction="1 1 0.005 0.0001 0.0001"/>
    <pair name="pad_right_cube" solref="0.01 1" solimp="0.95 0.995 0.0003" solreffriction="-10000 -350" geom1="pad_right" geom2="cube" condim="3" friction="1 1 0.005 0.0001 0.0001"/>
    <pair name="palm_cube" solref="0.01 1" solimp="0.95 0.995 0.0003" solreffriction="-10000 -350" geom1="palm" geom2="cube" condim="3" friction="1 1 0.005 0.0001 0.0001"/>
    <pair name="cube_support" geom1="support" geom2="cube" condim="3" friction="1 1 0.005 0.0001 0.0001"/>
    <pair name="tip_left_support" geom1="support" geom2="tip_left" condim="3" friction="1 1 0.005 0.0001 0.0001"/>
    <pair name="tip_right_support" geom1="support" geom2="tip_right" condim="3" friction="1 1 0.005 0.0001 0.0001"/>
  </contact>
</mujoco>
