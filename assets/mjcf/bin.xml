<!-- The stow task's bin (dockgrasp_mjx/envs/stow): an open box for the cube, its floor's top at
     the including body's origin. Inner 0.24 x 0.24 m, walls 0.07 m high and 0.01 m thick, of
     primitive boxes that touch only the cube (bin_contacts.xml). The site "bin" marks the floor's
     centre (the bin pose the task observes). -->
<mujoco>
  <geom name="bin_floor" class="collision" type="box" size="0.13 0.13 0.005" pos="0 0 -0.005" material="bin" group="1"/>
  <geom name="bin_wall_px" class="collision" type="box" size="0.005 0.13 0.035" pos="0.125 0 0.035" material="bin" group="1"/>
  <geom name="bin_wall_nx" class="collision" type="box" size="0.005 0.13 0.035" pos="-0.125 0 0.035" material="bin" group="1"/>
  <geom name="bin_wall_py" class="collision" type="box" size="0.12 0.005 0.035" pos="0 0.125 0.035" material="bin" group="1"/>
  <geom name="bin_wall_ny" class="collision" type="box" size="0.12 0.005 0.035" pos="0 -0.125 0.035" material="bin" group="1"/>
  <site name="bin" size="0.01" group="4"/>
</mujoco>
