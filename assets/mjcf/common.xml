<!-- Shared compiler settings, options, defaults and materials of both scenes.
     Angles in radians; euler = SDF rpy (R = Rz(yaw) Ry(pitch) Rx(roll), fixed axes "XYZ").
     iterations="8": with 4 Newton iterations the stiff pad contacts (contacts.xml) were left
     unconverged when a policy closed on a slightly tilted cube, and the solver launched the cube
     out of the fingers at 2-7 m/s; 8 removed that (tests/test_evaluation.py, docs/solver.md).
     ls_iterations="4" (8 before 2026-12-16): batched (vmapped) in MJX, the line search runs all
     ls_iterations every Newton iteration, converged or not; with 4 the same 512 evaluation
     episodes (static scene, mbzirc 0-2; two policies and the scripted baseline) ended
     identically and the CPU evaluation took 8-12% less time, and ls_iterations 2 with 4
     iterations dropped grasps (docs/solver.md).
     cone="elliptic" (MuJoCo's exact Coulomb cone) and warmstart="disable": the stiff gripper
     contacts of contacts.xml hold without creeping only on the elliptic cone, and MJX's float32
     Newton solver, started from the previous step's accelerations, launched held cubes on it;
     started from the unconstrained accelerations it does not (docs/physics_validation.md). -->
<mujoco>
  <compiler angle="radian" eulerseq="XYZ" autolimits="true" inertiafromgeom="false"/>
  <option timestep="0.005" integrator="implicitfast" cone="elliptic" iterations="8" ls_iterations="4">
    <flag eulerdamp="disable" warmstart="disable"/>
  </option>
  <size memory="4M"/>
  <visual>
    <global offwidth="1280" offheight="720" azimuth="-120" elevation="-20"/>
    <quality shadowsize="4096"/>
    <headlight ambient="0.35 0.35 0.35" diffuse="0.6 0.6 0.6"/>
  </visual>
  <default>
    <!-- Nothing collides unless listed as a <pair> in the scene: geoms default to no contact. -->
    <geom contype="0" conaffinity="0" condim="3" friction="1 0.005 0.0001"/>
    <default class="visual">
      <geom group="1"/>
    </default>
    <default class="collision">
      <geom group="3"/>
    </default>
    <joint armature="0.01"/>
  </default>
  <asset>
    <texture name="sky" type="skybox" builtin="gradient" rgb1="0.55 0.7 0.9" rgb2="0.95 0.97 1" width="256" height="256"/>
    <texture name="concrete" type="2d" builtin="flat" mark="random" random="0.15" rgb1="0.62 0.6 0.56" markrgb="0.5 0.48 0.45" width="256" height="256"/>
    <texture name="grid" type="2d" builtin="checker" rgb1="0.7 0.7 0.68" rgb2="0.6 0.6 0.58" width="256" height="256"/>
    <material name="hull" rgba="0.92 0.92 0.9 1"/>
    <material name="pontoon" rgba="0.25 0.28 0.32 1"/>
    <material name="cabin" rgba="0.85 0.45 0.1 1"/>
    <material name="arm" rgba="0.95 0.75 0.1 1"/>
    <material name="arm_dark" rgba="0.2 0.2 0.22 1"/>
    <material name="pad" rgba="0.1 0.1 0.1 1"/>
    <material name="dock" texture="concrete" texrepeat="4 4" rgba="1 1 1 1"/>
    <material name="floor" texture="grid" texrepeat="8 8"/>
    <material name="cube" rgba="0.85 0.1 0.1 1"/>
    <material name="water" rgba="0.1 0.35 0.6 0.55"/>
  </asset>
</mujoco>
