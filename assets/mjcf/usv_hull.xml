<!-- What the MBZIRC USV's hull body holds (reference §4): its free joint, the SDF inertia, the
     drawn geometry and the Oberon7 at arm_slot_0; usv.xml wraps it in the body "hull", and a scene
     with things of its own on the deck wraps it with them (an environment's MJCF). -->
<mujoco>
  <freejoint name="hull"/>
  <inertial pos="0 0 0" mass="727.247" diaginertia="935.646 1285.757 2072.475"/>
  <geom class="visual" type="cylinder" size="0.272196 3.5" pos="0 1.36239 -0.240119" euler="0 1.570796 0" material="pontoon"/>
  <geom class="visual" type="cylinder" size="0.272196 3.5" pos="0 -1.36239 -0.240119" euler="0 1.570796 0" material="pontoon"/>
  <geom class="visual" type="box" size="3.5 0.2722 0.22" pos="0 1.362 -0.0436" material="hull"/>
  <geom class="visual" type="box" size="3.5 0.2722 0.22" pos="0 -1.362 -0.0436" material="hull"/>
  <geom class="visual" type="box" size="2.12915 0.3455 0.0805" pos="0 -1.362 0.04" material="hull"/>
  <geom class="visual" type="box" size="0.7545 0.995 0.28" pos="0 0 0.389" material="cabin"/>
  <geom class="visual" type="box" size="0.76 0.995 0.014" pos="1.73 0 0.121" material="hull"/>
  <geom class="visual" type="box" size="0.76 0.995 0.014" pos="-1.73 0 0.121" material="hull"/>
  <geom class="visual" type="box" size="0.3 0.12 0.25" pos="0 1.55 0.49" material="hull"/>
  <site name="hull_origin" size="0.02" group="4"/>
  <body name="arm_slot_0" pos="0 1.7 0.74" euler="0 0 1.5708">
    <include file="oberon7.xml"/>
  </body>
</mujoco>
