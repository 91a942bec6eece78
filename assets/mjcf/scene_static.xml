<!-- The paper's training scene: the arm base fixed in the world, the cube on a plane (docs/design.md §2).
     The arm base pose equals the dock scene's calm-water one (set at load by dockgrasp_mjx/scene.py)
     and the plane is at the dock-top height, so both scenes share one task frame. -->
<mujoco model="dockgrasp_static">
  <include file="common.xml"/>
  <include file="oberon7_actuators.xml"/>
  <worldbody>
    <light name="sun" pos="2 -2 8" dir="-0.2 0.3 -1" directional="true" diffuse="0.8 0.8 0.8" castshadow="true"/>
    <geom name="support" class="collision" type="plane" size="4 4 0.05" pos="0 2.85 0.41" material="floor"/>
    <body name="pedestal" pos="0 1.7 1.0">
      <geom class="visual" type="box" size="0.15 0.15 0.3" pos="-0.05 0 -0.35" material="arm_dark"/>
      <body name="arm_slot_0" euler="0 0 1.5708">
        <include file="oberon7.xml"/>
      </body>
    </body>
    <include file="cube.xml"/>
  </worldbody>
  <include file="contacts.xml"/>
</mujoco>
