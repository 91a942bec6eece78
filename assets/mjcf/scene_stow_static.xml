<!-- The stow task's calm-water training scene: the static scene (scene_static.xml) with the bin
     where scene_stow.xml's is in calm water, as a part of the arm's mount (arm_slot_0 is placed
     at the floating scene's calm arm-base pose at load). -->
<mujoco model="dockgrasp_stow_static">
  <include file="common.xml"/>
  <include file="oberon7_actuators.xml"/>
  <asset>
    <material name="bin" rgba="0.15 0.55 0.25 1"/>
  </asset>
  <worldbody>
    <light name="sun" pos="2 -2 8" dir="-0.2 0.3 -1" directional="true" diffuse="0.8 0.8 0.8" castshadow="true"/>
    <geom name="support" class="collision" type="plane" size="4 4 0.05" pos="0 2.85 0.41" material="floor"/>
    <body name="pedestal" pos="0 1.7 1.0">
      <geom class="visual" type="box" size="0.15 0.15 0.3" pos="-0.05 0 -0.35" material="arm_dark"/>
      <body name="arm_slot_0" euler="0 0 1.5708">
        <include file="oberon7.xml"/>
        <body name="bin_mount" pos="0.15 -0.85 -0.36" euler="0 0 -1.5708">
          <include file="bin.xml"/>
        </body>
      </body>
    </body>
    <include file="cube.xml"/>
  </worldbody>
  <include file="contacts.xml"/>
  <include file="bin_contacts.xml"/>
</mujoco>
