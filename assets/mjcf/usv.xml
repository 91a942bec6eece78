<!-- The MBZIRC USV (reference §4): one free body of 727.247 kg with the SDF inertia, COM at its origin.
     Geometry is for drawing only (contype = conaffinity = 0): buoyancy, drag and station keeping
     are applied by dockgrasp_mjx/hydro.py through xfrc_applied. The Oberon7 is fixed at arm_slot_0. -->
<mujoco>
  <body name="hull" pos="0 0 0.27">
    <include file="usv_hull.xml"/>
  </body>
</mujoco>
