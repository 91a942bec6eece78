<!-- The object: a 0.10 m, 1 kg cube with friction 1 (docs/design.md §2). Its pose is set at reset. -->
<mujoco>
  <body name="cube" pos="0 2.7 0.5">
    <freejoint name="cube"/>
    <inertial pos="0 0 0" mass="1.0" diaginertia="0.0016667 0.0016667 0.0016667"/>
    <geom name="cube" class="collision" type="box" size="0.05 0.05 0.05" material="cube" group="1"/>
  </body>
</mujoco>
