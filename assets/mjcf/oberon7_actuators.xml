<!-- Joint position servos of the Oberon7 arm and gripper. forcerange = the SDF effort limits.
     Gravity compensation is routed through the actuators (actuatorgravcomp), so its reaction acts on
     the hull like a real feed-forward torque. Joint speed limits are enforced on the targets (kinematics.py).
     The equality ties each pad's hinge to its finger (pad angle = finger angle): the pads' parallel
     linkage (oberon7.xml). -->
<mujoco>
  <default>
    <default class="servo">
      <position ctrllimited="true"/>
    </default>
  </default>
  <actuator>
    <position class="servo" name="azimuth" joint="azimuth" kp="12000" kv="1000" ctrlrange="-2.0944 2.0944" forcerange="-200 200"/>
    <position class="servo" name="shoulder" joint="shoulder" kp="20000" kv="1500" ctrlrange="-1.5707964 1.5707964" forcerange="-5000 5000"/>
    <position class="servo" name="elbow" joint="elbow" kp="8000" kv="500" ctrlrange="-1.5707964 1.04719758" forcerange="-300 300"/>
    <position class="servo" name="roll" joint="roll" kp="3000" kv="10" ctrlrange="-2.35619456 2.35619456" forcerange="-1000 1000"/>
    <position class="servo" name="pitch" joint="pitch" kp="1500" kv="40" ctrlrange="-1.5707964 1.5707964" forcerange="-50 50"/>
    <position class="servo" name="wrist" joint="wrist" kp="200" kv="4" ctrlrange="-6.2832 6.2832" forcerange="-10 10"/>
    <position class="servo" name="finger_left" joint="finger_left" kp="50" kv="0.5" ctrlrange="0 1.047092831" forcerange="-30 30"/>
    <position class="servo" name="finger_right" joint="finger_right" kp="50" kv="0.5" ctrlrange="0 1.047092831" forcerange="-30 30"/>
  </actuator>
  <equality>
    <joint name="pad_link_left" joint1="pad_hinge_left" joint2="finger_left" polycoef="0 1 0 0 0"/>
    <joint name="pad_link_right" joint1="pad_hinge_right" joint2="finger_right" polycoef="0 1 0 0 0"/>
  </equality>
</mujoco>
