<!-- Oberon7 arm + two-finger rotary gripper (reference/mbzirc_model.md §1, §3).
     Included inside a mount body whose frame is the arm's arm_mount_point (base origin, azimuth axis).
     Body frame = SDF joint frame; inertias are the SDF diagonal values at the listed COM (a
     fingertip's mass is the SDF's 1.125505 kg less its pad body's 0.02 kg).
     Arm bodies carry gravcomp routed through the joint actuators (a gravity feed-forward; sim.py
     removes its side effect on the hull so the hull still carries the arm's weight).
     Only the pads, the palm and the fingertip spheres take part in contacts (pairs in the scenes).
     Each pad hangs on a hinge (pad_hinge_*: axis parallel to the finger joint through the centre
     of the pad's inner face) tied to its finger joint by a joint equality (pad_link_*,
     oberon7_actuators.xml), as a parallel-jaw linkage: the pads stay parallel to the palm's
     closing plane at every opening and meet a cube face to face (4 contact points each), where
     pads fixed to the rotary fingers met a 10 cm cube ~22 deg off, along one edge, and a contact
     that does not creep wedged the cube out (docs/physics_validation.md#pads-that-meet-the-cubes-face). -->
<mujoco>
  <body name="arm_base">
    <inertial pos="-0.101581 -0.001371 -0.009781" mass="9.674677" diaginertia="0.0511732 0.0836772 0.0958033"/>
    <geom class="visual" type="box" size="0.09 0.065 0.0565655" pos="-0.16 0 0" euler="1.5708 0 0" material="arm_dark"/>
    <geom class="visual" type="cylinder" size="0.0485029 0.025" pos="-0.0203551 0.00103727 0" material="arm_dark"/>
    <site name="arm_base" size="0.01" rgba="0 1 0 1" group="4"/>
    <body name="shoulder_link" gravcomp="1">
      <joint name="azimuth" actuatorgravcomp="true" axis="0 0 1" range="-2.0944 2.0944" damping="100"/>
      <inertial pos="0.03967 0.005441 0.017383" mass="6.722252" diaginertia="0.042584 0.0513258 0.0295765"/>
      <geom class="visual" type="cylinder" size="0.068184 0.06" pos="0.03967 0.005441 0.017383" material="arm"/>
      <body name="upper_arm" gravcomp="1" pos="0.06955 0.00015 0.01536" euler="1.570796 0 0">
        <joint name="shoulder" actuatorgravcomp="true" axis="0 0 1" range="-1.5707964 1.5707964" damping="50"/>
        <inertial pos="0.312501 0.017478 -2e-6" mass="12.4444" diaginertia="0.0378234 0.4114882 0.4154209"/>
        <geom class="visual" type="cylinder" size="0.0709445 0.25" pos="0.312501 0.017478 -2e-6" euler="0 1.570796 0" material="arm"/>
        <body name="elbow_link" gravcomp="1" pos="0.55616 -0.01229 0">
          <joint name="elbow" actuatorgravcomp="true" axis="0 0 1" range="-1.5707964 1.04719758" damping="50"/>
          <inertial pos="0.125269 -0.074675 0" mass="10.314509" diaginertia="0.0717198 0.0724091 0.1027618"/>
          <geom class="visual" type="cylinder" size="0.077562 0.122656" pos="0.125269 -0.074675 0" euler="0 1.570796 1.570796" material="arm"/>
          <body name="forearm" gravcomp="1" pos="0.1349014 -0.1936267 0" euler="1.570796 0 0">
            <joint name="roll" actuatorgravcomp="true" axis="0 0 1" range="-2.35619456 2.35619456" damping="300"/>
            <inertial pos="0 0 0.1579788" mass="8.546262" diaginertia="0.0961794 0.0961902 0.032684"/>
            <geom class="visual" type="cylinder" size="0.0757275 0.1674135" pos="0 0 0.1579788" material="arm"/>
            <body name="wrist_link" gravcomp="1" pos="0 0 0.3159576062982343" euler="-1.570796 -1.570796 0">
              <joint name="pitch" actuatorgravcomp="true" axis="0 0 1" range="-1.5707964 1.5707964" damping="10"/>
              <inertial pos="0.104016 0.003308 -2.7e-5" mass="3.902424" diaginertia="0.0104282 0.0211537 0.0205267"/>
              <geom class="visual" type="cylinder" size="0.065187 0.109602" pos="0.104016 0.003308 -2.7e-5" euler="0 1.570796 0" material="arm_dark"/>
              <geom class="visual" type="box" size="0.015 0.015 0.015" pos="0.19 0.075 0" material="pad"/>
              <body name="end_effector" gravcomp="1" pos="0.19304 0 0" euler="-1.570796 0 0">
                <joint name="wrist" actuatorgravcomp="true" axis="1 0 0" range="-6.2832 6.2832" damping="10"/>
                <inertial pos="0.024426 0 -1.4e-5" mass="3.461146" diaginertia="0.00774522 0.00536143 0.00557056"/>
                <geom name="palm" class="collision" type="box" size="0.025 0.0587135 0.057149" pos="0.024426 0 -1.4e-5" material="arm_dark" group="1"/>
                <site name="grasp_center" pos="0.1817 0 0" size="0.008" rgba="0 0.8 1 1" group="4"/>
                <body name="finger_left" gravcomp="1" pos="0.0444267 0.0391376 0">
                  <joint name="finger_left" actuatorgravcomp="true" axis="0 0 1" range="0 1.047092831" damping="5"/>
                  <inertial pos="0.025268 -0.001931 -7.9e-5" mass="0.879771" diaginertia="0.000378331 0.000886148 0.000919231"/>
                  <geom class="visual" type="box" size="0.035 0.012 0.015" pos="0.03 0 0" material="arm_dark"/>
                  <body name="finger_tip_left" gravcomp="1" pos="0.06431 0 0" euler="3.141593 0 0">
                    <inertial pos="0.027744 0.017278 0" mass="1.105505" diaginertia="0.000611047 0.00134903 0.00121556"/>
                    <geom class="visual" type="box" size="0.04 0.008 0.015" pos="0.035 0.02 0" material="arm_dark"/>
                    <body name="pad_body_left" pos="0.073 0.0323 0">
                      <joint name="pad_hinge_left" type="hinge" axis="0 0 1" damping="0.05" armature="0.001"/>
                      <inertial pos="0 0.0025 0" mass="0.02" diaginertia="1e-5 1e-5 1e-5"/>
                      <geom name="pad_left" class="collision" type="box" size="0.015 0.0025 0.019" pos="0 0.0025 0" material="pad" group="1"/>
                    </body>
                    <geom name="tip_left" class="collision" type="sphere" size="0.006" pos="0.082 0.0348 0"/>
                  </body>
                </body>
                <body name="finger_right" gravcomp="1" pos="0.0444267 -0.0391376 0">
                  <joint name="finger_right" actuatorgravcomp="true" axis="0 0 -1" range="0 1.047092831" damping="5"/>
                  <inertial pos="0.025268 0.001931 -7.9e-5" mass="0.879771" diaginertia="0.000378331 0.000886148 0.000919231"/>
                  <geom class="visual" type="box" size="0.035 0.012 0.015" pos="0.03 0 0" material="arm_dark"/>
                  <body name="finger_tip_right" gravcomp="1" pos="0.06431 0 0">
                    <inertial pos="0.027744 0.017278 0" mass="1.105505" diaginertia="0.000611047 0.00134903 0.00121556"/>
                    <geom class="visual" type="box" size="0.04 0.008 0.015" pos="0.035 0.02 0" material="arm_dark"/>
                    <body name="pad_body_right" pos="0.073 0.0323 0">
                      <joint name="pad_hinge_right" type="hinge" axis="0 0 1" damping="0.05" armature="0.001"/>
                      <inertial pos="0 0.0025 0" mass="0.02" diaginertia="1e-5 1e-5 1e-5"/>
                      <geom name="pad_right" class="collision" type="box" size="0.015 0.0025 0.019" pos="0 0.0025 0" material="pad" group="1"/>
                    </body>
                    <geom name="tip_right" class="collision" type="sphere" size="0.006" pos="0.082 0.0348 0"/>
                  </body>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </body>
</mujoco>
