<!-- The bin's only contacts: its floor and walls with the cube (bin.xml), friction 1 as the dock's. -->
<mujoco>
  <contact>
    <pair name="bin_floor_cube" geom1="bin_floor" geom2="cube" condim="3" friction="1 1 0.005 0.0001 0.0001"/>
    <pair name="bin_wall_px_cube" geom1="bin_wall_px" geom2="cube" condim="3" friction="1 1 0.005 0.0001 0.0001"/>
    <pair name="bin_wall_nx_cube" geom1="bin_wall_nx" geom2="cube" condim="3" friction="1 1 0.005 0.0001 0.0001"/>
    <pair name="bin_wall_py_cube" geom1="bin_wall_py" geom2="cube" condim="3" friction="1 1 0.005 0.0001 0.0001"/>
    <pair name="bin_wall_ny_cube" geom1="bin_wall_ny" geom2="cube" condim="3" friction="1 1 0.005 0.0001 0.0001"/>
  </contact>
</mujoco>
