<!-- The stow task at sea: the dock scene (scene_dock.xml) with a bin on a bracket at the hull's
     starboard gunwale, 0.85 m forward of the arm's mount and 0.15 m outboard of it, its floor
     0.36 m below the arm base (0.23 m above the dock top in calm water, more than the hull's
     heave at mbzirc 2): in the arm's top-grasp reach at the resting, over-the-wall and lifted
     heights (docs/stow.md, "Where the bin is"). -->
<mujoco model="dockgrasp_stow">
  <include file="common.xml"/>
  <include file="oberon7_actuators.xml"/>
  <asset>
    <material name="support_hidden" rgba="0 0 0 0"/>
    <material name="bin" rgba="0.15 0.55 0.25 1"/>
  </asset>
  <worldbody>
    <light name="sun" pos="2 -2 8" dir="-0.2 0.3 -1" directional="true" diffuse="0.8 0.8 0.8" castshadow="true"/>
    <geom name="water" class="visual" type="plane" size="40 40 0.1" pos="0 0 0" material="water"/>
    <geom name="dock" class="visual" type="box" size="3 0.8 0.5" pos="0 2.85 -0.09" material="dock"/>
    <geom name="support" class="collision" type="plane" size="3 0.8 0.05" pos="0 2.85 0.41" material="support_hidden"/>
    <body name="hull" pos="0 0 0.27">
      <include file="usv_hull.xml"/>
      <body name="bin_mount" pos="0.85 1.85 0.38">
        <geom class="visual" type="box" size="0.02 0.12 0.1" pos="0 -0.13 -0.1" material="arm_dark"/>
        <include file="bin.xml"/>
      </body>
    </body>
    <include file="cube.xml"/>
  </worldbody>
  <include file="contacts.xml"/>
  <include file="bin_contacts.xml"/>
</mujoco>
