<!-- The test scene: the floating USV with the Oberon7 beside a fixed dock (docs/design.md §2).
     World frame: z = 0 is the visual still-water plane, x forward along the hull at rest.
     The hull rests at its calm-water equilibrium (set at load by dockgrasp_mjx/scene.py). -->
<mujoco model="dockgrasp_dock">
  <include file="common.xml"/>
  <include file="oberon7_actuators.xml"/>
  <asset>
    <material name="support_hidden" rgba="0 0 0 0"/>
  </asset>
  <worldbody>
    <light name="sun" pos="2 -2 8" dir="-0.2 0.3 -1" directional="true" diffuse="0.8 0.8 0.8" castshadow="true"/>
    <geom name="water" class="visual" type="plane" size="40 40 0.1" pos="0 0 0" material="water"/>
    <!-- Dock: a fixed quay beside the hull's arm (+y) side; top at the support height. -->
    <geom name="dock" class="visual" type="box" size="3 0.8 0.5" pos="0 2.85 -0.09" material="dock"/>
    <geom name="support" class="collision" type="plane" size="3 0.8 0.05" pos="0 2.85 0.41" material="support_hidden"/>
    <include file="usv.xml"/>
    <include file="cube.xml"/>
  </worldbody>
  <include file="contacts.xml"/>
</mujoco>
