<?xml version="1.0"?>
<!-- An upper-body humanoid on legs: a pelvis root, two 6-joint legs, a 3-joint
     waist, a 2-joint neck, and two arms of a 2-joint shoulder girdle and 7
     joints each, with a thumb on the left hand and a two-phalanx index finger
     (a mimic joint) on the right, laid out as vendors ship their descriptions:
     written for rmuq's tests, not any product. -->
<robot name="demo_humanoid">
  <material name="grey"><color rgba="0.6 0.6 0.6 1"/></material>
  <material name="white"><color rgba="0.95 0.95 0.95 1"/></material>
  <material name="black"><color rgba="0.1 0.1 0.1 1"/></material>
  <link name="pelvis">
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="package://demo_humanoid_description/meshes/visual/pelvis.dae"/></geometry><material name="grey"/></visual>
    <collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="package://demo_humanoid_description/meshes/collision/pelvis.stl"/></geometry></collision>
    <inertial>
      <origin xyz="0 0 -0.02" rpy="0 0 0"/>
      <mass value="8.2"/>
      <inertia ixx="0.07489" ixy="0" ixz="0" iyy="0.03553" iyz="0" izz="0.08364"/>
    </inertial>
  </link>
  <joint name="left_hip_yaw_joint" type="revolute">
    <parent link="pelvis"/>
    <child link="left_hip_yaw_link"/>
    <origin xyz="0 0.09 -0.07" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.5" upper="0.5" effort="120" velocity="8"/>
    <dynamics damping="0.5" friction="0.2"/>
  </joint>
  <link name="left_hip_yaw_link">
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="package://demo_humanoid_description/meshes/visual/left_hip_yaw_link.dae"/></geometry><material name="grey"/></visual>
    <collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="package://demo_humanoid_description/meshes/collision/left_hip_yaw_link.stl"/></geometry></collision>
    <inertial>
      <origin xyz="0 0 -0.04" rpy="0 0 0"/>
      <mass value="1.6"/>
      <inertia ixx="0.002187" ixy="0" ixz="0" iyy="0.002187" iyz="0" izz="0.001707"/>
    </inertial>
  </link>
  <transmission name="left_hip_yaw_joint_trans">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="left_hip_yaw_joint"><hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface></joint>
    <actuator name="left_hip_yaw_joint_motor">
      <hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface>
      <mechanicalReduction>50</mechanicalReduction>
    </actuator>
  </transmission>
  <joint name="left_hip_roll_joint" type="revolute">
    <parent link="left_hip_yaw_link"/>
    <child link="left_hip_roll_link"/>
    <origin xyz="0 0 -0.06" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.4" upper="0.4" effort="120" velocity="8"/>
    <dynamics damping="0.5" friction="0.2"/>
  </joint>
  <link name="left_hip_roll_link">
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="package://demo_humanoid_description/meshes/visual/left_hip_roll_link.dae"/></geometry><material name="grey"/></visual>
    <collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="package://demo_humanoid_description/meshes/collision/left_hip_roll_link.stl"/></geometry></collision>
    <inertial>
      <origin xyz="0 0 -0.02" rpy="0 0 0"/>
      <mass value="1.4"/>
      <inertia ixx="0.001493" ixy="0" ixz="0" iyy="0.001913" iyz="0" izz="0.001913"/>
    </inertial>
  </link>
  <transmission name="left_hip_roll_joint_trans">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="left_hip_roll_joint"><hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface></joint>
    <actuator name="left_hip_roll_joint_motor">
      <hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface>
      <mechanicalReduction>50</mechanicalReduction>
    </actuator>
  </transmission>
  <joint name="left_hip_pitch_joint" type="revolute">
    <parent link="left_hip_roll_link"/>
    <child link="left_hip_pitch_link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.6" upper="0.5" effort="200" velocity="8"/>
    <dynamics damping="0.5" friction="0.2"/>
  </joint>
  <link name="left_hip_pitch_link">
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="package://demo_humanoid_description/meshes/visual/left_hip_pitch_link.dae"/></geometry><material name="grey"/></visual>
    <collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="package://demo_humanoid_description/meshes/collision/left_hip_pitch_link.stl"/></geometry></collision>
    <inertial>
      <origin xyz="0 0 -0.16" rpy="0 0 0"/>
      <mass value="4.1"/>
      <inertia ixx="0.0492" ixy="0" ixz="0" iyy="0.0492" iyz="0" izz="0.00984"/>
    </inertial>
  </link>
  <transmission name="left_hip_pitch_joint_trans">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="left_hip_pitch_joint"><hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface></joint>
    <actuator name="left_hip_pitch_joint_motor">
      <hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface>
      <mechanicalReduction>50</mechanicalReduction>
    </actuator>
  </transmission>
  <joint name="left_knee_joint" type="revolute">
    <parent link="left_hip_pitch_link"/>
    <child link="left_knee_link"/>
    <origin xyz="0 0 -0.4" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="0.1" upper="2.4" effort="200" velocity="8"/>
    <dynamics damping="0.5" friction="0.2"/>
  </joint>
  <link name="left_knee_link">
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="package://demo_humanoid_description/meshes/visual/left_knee_link.dae"/></geometry><material name="grey"/></visual>
    <collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="package://demo_humanoid_description/meshes/collision/left_knee_link.stl"/></geometry></collision>
    <inertial>
      <origin xyz="0 0 -0.17" rpy="0 0 0"/>
      <mass value="2.9"/>
      <inertia ixx="0.03731" ixy="0" ixz="0" iyy="0.03731" iyz="0" izz="0.004833"/>
    </inertial>
  </link>
  <transmission name="left_knee_joint_trans">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="left_knee_joint"><hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface></joint>
    <actuator name="left_knee_joint_motor">
      <hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface>
      <mechanicalReduction>50</mechanicalReduction>
    </actuator>
  </transmission>
  <joint name="left_ankle_pitch_joint" type="revolute">
    <parent link="left_knee_link"/>
    <child link="left_ankle_pitch_link"/>
    <origin xyz="0 0 -0.4" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-0.8" upper="0.6" effort="60" velocity="8"/>
    <dynamics damping="0.5" friction="0.2"/>
  </joint>
  <link name="left_ankle_pitch_link">
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="package://demo_humanoid_description/meshes/visual/left_ankle_pitch_link.dae"/></geometry><material name="grey"/></visual>
    <collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="package://demo_humanoid_description/meshes/collision/left_ankle_pitch_link.stl"/></geometry></collision>
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.5"/>
      <inertia ixx="0.0002083" ixy="0" ixz="0" iyy="0.0002083" iyz="0" izz="0.0002083"/>
    </inertial>
  </link>
  <transmission name="left_ankle_pitch_joint_trans">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="left_ankle_pitch_joint"><hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface></joint>
    <actuator name="left_ankle_pitch_joint_motor">
      <hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface>
      <mechanicalReduction>50</mechanicalReduction>
    </actuator>
  </transmission>
  <joint name="left_ankle_roll_joint" type="revolute">
    <parent link="left_ankle_pitch_link"/>
    <child link="left_ankle_roll_link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.3" upper="0.3" effort="40" velocity="8"/>
    <dynamics damping="0.5" friction="0.2"/>
  </joint>
  <link name="left_ankle_roll_link">
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="package://demo_humanoid_description/meshes/visual/left_ankle_roll_link.dae"/></geometry><material name="grey"/></visual>
    <collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="package://demo_humanoid_description/meshes/collision/left_ankle_roll_link.stl"/></geometry></collision>
    <inertial>
      <origin xyz="0.03 0 -0.04" rpy="0 0 0"/>
      <mass value="1.1"/>
      <inertia ixx="0.001146" ixy="0" ixz="0" iyy="0.004666" iyz="0" izz="0.005353"/>
    </inertial>
  </link>
  <transmission name="left_ankle_roll_joint_trans">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="left_ankle_roll_joint"><hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface></joint>
    <actuator name="left_ankle_roll_joint_motor">
      <hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface>
      <mechanicalReduction>50</mechanicalReduction>
    </actuator>
  </transmission>
  <joint name="right_hip_yaw_joint" type="revolute">
    <parent link="pelvis"/>
    <child link="right_hip_yaw_link"/>
    <origin xyz="0 -0.09 -0.07" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.5" upper="0.5" effort="120" velocity="8"/>
    <dynamics damping="0.5" friction="0.2"/>
  </joint>
  <link name="right_hip_yaw_link">
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="package://demo_humanoid_description/meshes/visual/right_hip_yaw_link.dae"/></geometry><material name="grey"/></visual>
    <collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="package://demo_humanoid_description/meshes/collision/right_hip_yaw_link.stl"/></geometry></collision>
    <inertial>
      <origin xyz="0 0 -0.04" rpy="0 0 0"/>
      <mass value="1.6"/>
      <inertia ixx="0.002187" ixy="0" ixz="0" iyy="0.002187" iyz="0" izz="0.001707"/>
    </inertial>
  </link>
  <transmission name="right_hip_yaw_joint_trans">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="right_hip_yaw_joint"><hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface></joint>
    <actuator name="right_hip_yaw_joint_motor">
      <hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface>
      <mechanicalReduction>50</mechanicalReduction>
    </actuator>
  </transmission>
  <joint name="right_hip_roll_joint" type="revolute">
    <parent link="right_hip_yaw_link"/>
    <child link="right_hip_roll_link"/>
    <origin xyz="0 0 -0.06" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.4" upper="0.4" effort="120" velocity="8"/>
    <dynamics damping="0.5" friction="0.2"/>
  </joint>
  <link name="right_hip_roll_link">
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="package://demo_humanoid_description/meshes/visual/right_hip_roll_link.dae"/></geometry><material name="grey"/></visual>
    <collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="package://demo_humanoid_description/meshes/collision/right_hip_roll_link.stl"/></geometry></collision>
    <inertial>
      <origin xyz="0 0 -0.02" rpy="0 0 0"/>
      <mass value="1.4"/>
      <inertia ixx="0.001493" ixy="0" ixz="0" iyy="0.001913" iyz="0" izz="0.001913"/>
    </inertial>
  </link>
  <transmission name="right_hip_roll_joint_trans">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="right_hip_roll_joint"><hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface></joint>
    <actuator name="right_hip_roll_joint_motor">
      <hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface>
      <mechanicalReduction>50</mechanicalReduction>
    </actuator>
  </transmission>
  <joint name="right_hip_pitch_joint" type="revolute">
    <parent link="right_hip_roll_link"/>
    <child link="right_hip_pitch_link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.6" upper="0.5" effort="200" velocity="8"/>
    <dynamics damping="0.5" friction="0.2"/>
  </joint>
  <link name="right_hip_pitch_link">
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="package://demo_humanoid_description/meshes/visual/right_hip_pitch_link.dae"/></geometry><material name="grey"/></visual>
    <collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="package://demo_humanoid_description/meshes/collision/right_hip_pitch_link.stl"/></geometry></collision>
    <inertial>
      <origin xyz="0 0 -0.16" rpy="0 0 0"/>
      <mass value="4.1"/>
      <inertia ixx="0.0492" ixy="0" ixz="0" iyy="0.0492" iyz="0" izz="0.00984"/>
    </inertial>
  </link>
  <transmission name="right_hip_pitch_joint_trans">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="right_hip_pitch_joint"><hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface></joint>
    <actuator name="right_hip_pitch_joint_motor">
      <hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface>
      <mechanicalReduction>50</mechanicalReduction>
    </actuator>
  </transmission>
  <joint name="right_knee_joint" type="revolute">
    <parent link="right_hip_pitch_link"/>
    <child link="right_knee_link"/>
    <origin xyz="0 0 -0.4" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="0.1" upper="2.4" effort="200" velocity="8"/>
    <dynamics damping="0.5" friction="0.2"/>
  </joint>
  <link name="right_knee_link">
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="package://demo_humanoid_description/meshes/visual/right_knee_link.dae"/></geometry><material name="grey"/></visual>
    <collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="package://demo_humanoid_description/meshes/collision/right_knee_link.stl"/></geometry></collision>
    <inertial>
      <origin xyz="0 0 -0.17" rpy="0 0 0"/>
      <mass value="2.9"/>
      <inertia ixx="0.03731" ixy="0" ixz="0" iyy="0.03731" iyz="0" izz="0.004833"/>
    </inertial>
  </link>
  <transmission name="right_knee_joint_trans">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="right_knee_joint"><hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface></joint>
    <actuator name="right_knee_joint_motor">
      <hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface>
      <mechanicalReduction>50</mechanicalReduction>
    </actuator>
  </transmission>
  <joint name="right_ankle_pitch_joint" type="revolute">
    <parent link="right_knee_link"/>
    <child link="right_ankle_pitch_link"/>
    <origin xyz="0 0 -0.4" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-0.8" upper="0.6" effort="60" velocity="8"/>
    <dynamics damping="0.5" friction="0.2"/>
  </joint>
  <link name="right_ankle_pitch_link">
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="package://demo_humanoid_description/meshes/visual/right_ankle_pitch_link.dae"/></geometry><material name="grey"/></visual>
    <collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="package://demo_humanoid_description/meshes/collision/right_ankle_pitch_link.stl"/></geometry></collision>
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.5"/>
      <inertia ixx="0.0002083" ixy="0" ixz="0" iyy="0.0002083" iyz="0" izz="0.0002083"/>
    </inertial>
  </link>
  <transmission name="right_ankle_pitch_joint_trans">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="right_ankle_pitch_joint"><hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface></joint>
    <actuator name="right_ankle_pitch_joint_motor">
      <hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface>
      <mechanicalReduction>50</mechanicalReduction>
    </actuator>
  </transmission>
  <joint name="right_ankle_roll_joint" type="revolute">
    <parent link="right_ankle_pitch_link"/>
    <child link="right_ankle_roll_link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.3" upper="0.3" effort="40" velocity="8"/>
    <dynamics damping="0.5" friction="0.2"/>
  </joint>
  <link name="right_ankle_roll_link">
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="package://demo_humanoid_description/meshes/visual/right_ankle_roll_link.dae"/></geometry><material name="grey"/></visual>
    <collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="package://demo_humanoid_description/meshes/collision/right_ankle_roll_link.stl"/></geometry></collision>
    <inertial>
      <origin xyz="0.03 0 -0.04" rpy="0 0 0"/>
      <mass value="1.1"/>
      <inertia ixx="0.001146" ixy="0" ixz="0" iyy="0.004666" iyz="0" izz="0.005353"/>
    </inertial>
  </link>
  <transmission name="right_ankle_roll_joint_trans">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="right_ankle_roll_joint"><hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface></joint>
    <actuator name="right_ankle_roll_joint_motor">
      <hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface>
      <mechanicalReduction>50</mechanicalReduction>
    </actuator>
  </transmission>
  <joint name="waist_yaw_joint" type="revolute">
    <parent link="pelvis"/>
    <child link="waist_yaw_link"/>
    <origin xyz="0 0 0.08" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.6" upper="2.6" effort="90" velocity="4"/>
    <dynamics damping="0.8" friction="0.3"/>
  </joint>
  <link name="waist_yaw_link">
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="package://demo_humanoid_description/meshes/visual/waist_yaw_link.dae"/></geometry><material name="grey"/></visual>
    <collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="package://demo_humanoid_description/meshes/collision/waist_yaw_link.stl"/></geometry></collision>
    <inertial>
      <origin xyz="0 0 0.03" rpy="0 0 0"/>
      <mass value="1.1"/>
      <inertia ixx="0.001247" ixy="0" ixz="0" iyy="0.001247" iyz="0" izz="0.001833"/>
    </inertial>
  </link>
  <transmission name="waist_yaw_joint_trans">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="waist_yaw_joint"><hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface></joint>
    <actuator name="waist_yaw_joint_motor">
      <hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface>
      <mechanicalReduction>100</mechanicalReduction>
    </actuator>
  </transmission>
  <joint name="waist_pitch_joint" type="revolute">
    <parent link="waist_yaw_link"/>
    <child link="waist_pitch_link"/>
    <origin xyz="0 0 0.06" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-0.5" upper="0.9" effort="150" velocity="4"/>
    <dynamics damping="0.8" friction="0.3"/>
  </joint>
  <link name="waist_pitch_link">
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="package://demo_humanoid_description/meshes/visual/waist_pitch_link.dae"/></geometry><material name="grey"/></visual>
    <collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="package://demo_humanoid_description/meshes/collision/waist_pitch_link.stl"/></geometry></collision>
    <inertial>
      <origin xyz="0 0 0.02" rpy="0 0 0"/>
      <mass value="1.3"/>
      <inertia ixx="0.00195" ixy="0" ixz="0" iyy="0.001473" iyz="0" izz="0.002643"/>
    </inertial>
  </link>
  <transmission name="waist_pitch_joint_trans">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="waist_pitch_joint"><hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface></joint>
    <actuator name="waist_pitch_joint_motor">
      <hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface>
      <mechanicalReduction>100</mechanicalReduction>
    </actuator>
  </transmission>
  <joint name="waist_roll_joint" type="revolute">
    <parent link="waist_pitch_link"/>
    <child link="torso"/>
    <origin xyz="0 0 0.05" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.5" upper="0.5" effort="150" velocity="4"/>
    <dynamics damping="0.8" friction="0.3"/>
  </joint>
  <link name="torso">
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="package://demo_humanoid_description/meshes/visual/torso.dae"/></geometry><material name="grey"/></visual>
    <collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="package://demo_humanoid_description/meshes/collision/torso.stl"/></geometry></collision>
    <inertial>
      <origin xyz="0.005 0 0.2" rpy="0 0 0"/>
      <mass value="11.5"/>
      <inertia ixx="0.2672" ixy="0.002" ixz="-0.001" iyy="0.2074" iyz="0" izz="0.1365"/>
    </inertial>
  </link>
  <transmission name="waist_roll_joint_trans">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="waist_roll_joint"><hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface></joint>
    <actuator name="waist_roll_joint_motor">
      <hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface>
      <mechanicalReduction>100</mechanicalReduction>
    </actuator>
  </transmission>
  <joint name="imu_joint" type="fixed">
    <parent link="torso"/>
    <child link="imu_link"/>
    <origin xyz="0.02 0 0.15" rpy="0 0 0"/>
  </joint>
  <link name="imu_link"/>
  <joint name="neck_yaw_joint" type="revolute">
    <parent link="torso"/>
    <child link="neck_link"/>
    <origin xyz="0 0 0.43" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.2" upper="1.2" effort="10" velocity="4"/>
    <dynamics damping="0.1" friction="0.05"/>
  </joint>
  <link name="neck_link">
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="package://demo_humanoid_description/meshes/visual/neck_link.dae"/></geometry><material name="grey"/></visual>
    <collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="package://demo_humanoid_description/meshes/collision/neck_link.stl"/></geometry></collision>
    <inertial>
      <origin xyz="0 0 0.02" rpy="0 0 0"/>
      <mass value="0.35"/>
      <inertia ixx="0.0001517" ixy="0" ixz="0" iyy="0.0001517" iyz="0" izz="0.0001575"/>
    </inertial>
  </link>
  <joint name="neck_pitch_joint" type="revolute">
    <parent link="neck_link"/>
    <child link="head"/>
    <origin xyz="0 0 0.05" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-0.6" upper="0.8" effort="10" velocity="4"/>
    <dynamics damping="0.1" friction="0.05"/>
  </joint>
  <link name="head">
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="package://demo_humanoid_description/meshes/visual/head.dae"/></geometry><material name="grey"/></visual>
    <collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="package://demo_humanoid_description/meshes/collision/head.stl"/></geometry></collision>
    <inertial>
      <origin xyz="0.02 0 0.1" rpy="0 0 0"/>
      <mass value="3.4"/>
      <inertia ixx="0.0219" ixy="0" ixz="0.0004" iyy="0.02505" iyz="0" izz="0.01952"/>
    </inertial>
  </link>
  <joint name="head_camera_joint" type="fixed">
    <parent link="head"/>
    <child link="head_camera_link"/>
    <origin xyz="0.09 0 0.11" rpy="0 0 0"/>
  </joint>
  <link name="head_camera_link"/>
  <joint name="left_clavicle_yaw_joint" type="revolute">
    <parent link="torso"/>
    <child link="left_clavicle"/>
    <origin xyz="0 0.09 0.33" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.3" upper="0.3" effort="60" velocity="6"/>
    <dynamics damping="0.3" friction="0.1"/>
  </joint>
  <link name="left_clavicle">
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="package://demo_humanoid_description/meshes/visual/left_clavicle.dae"/></geometry><material name="grey"/></visual>
    <collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="package://demo_humanoid_description/meshes/collision/left_clavicle.stl"/></geometry></collision>
    <inertial>
      <origin xyz="0 0.03 0" rpy="0 0 0"/>
      <mass value="0.6"/>
      <inertia ixx="0.0005" ixy="0" ixz="0" iyy="0.00036" iyz="0" izz="0.0005"/>
    </inertial>
  </link>
  <transmission name="left_clavicle_yaw_joint_trans">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="left_clavicle_yaw_joint"><hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface></joint>
    <actuator name="left_clavicle_yaw_joint_motor">
      <hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface>
      <mechanicalReduction>100</mechanicalReduction>
    </actuator>
  </transmission>
  <joint name="left_clavicle_roll_joint" type="revolute">
    <parent link="left_clavicle"/>
    <child link="left_scapula"/>
    <origin xyz="0 0.06 0.02" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.2" upper="0.4" effort="60" velocity="6"/>
    <dynamics damping="0.3" friction="0.1"/>
  </joint>
  <link name="left_scapula">
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="package://demo_humanoid_description/meshes/visual/left_scapula.dae"/></geometry><material name="grey"/></visual>
    <collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="package://demo_humanoid_description/meshes/collision/left_scapula.stl"/></geometry></collision>
    <inertial>
      <origin xyz="0 0.03 0" rpy="0 0 0"/>
      <mass value="0.5"/>
      <inertia ixx="0.0004167" ixy="0" ixz="0" iyy="0.0003" iyz="0" izz="0.0004167"/>
    </inertial>
  </link>
  <transmission name="left_clavicle_roll_joint_trans">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="left_clavicle_roll_joint"><hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface></joint>
    <actuator name="left_clavicle_roll_joint_motor">
      <hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface>
      <mechanicalReduction>100</mechanicalReduction>
    </actuator>
  </transmission>
  <joint name="left_shoulder_pitch_joint" type="revolute">
    <parent link="left_scapula"/>
    <child link="left_shoulder_pitch_link"/>
    <origin xyz="0 0.07 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-3" upper="1.2" effort="80" velocity="6"/>
    <dynamics damping="0.3" friction="0.1"/>
  </joint>
  <link name="left_shoulder_pitch_link">
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="package://demo_humanoid_description/meshes/visual/left_shoulder_pitch_link.dae"/></geometry><material name="grey"/></visual>
    <collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="package://demo_humanoid_description/meshes/collision/left_shoulder_pitch_link.stl"/></geometry></collision>
    <inertial>
      <origin xyz="0 0.03 0" rpy="0 0 0"/>
      <mass value="1"/>
      <inertia ixx="0.001067" ixy="0" ixz="0" iyy="0.001067" iyz="0" izz="0.001067"/>
    </inertial>
  </link>
  <transmission name="left_shoulder_pitch_joint_trans">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="left_shoulder_pitch_joint"><hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface></joint>
    <actuator name="left_shoulder_pitch_joint_motor">
      <hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface>
      <mechanicalReduction>100</mechanicalReduction>
    </actuator>
  </transmission>
  <joint name="left_shoulder_roll_joint" type="revolute">
    <parent link="left_shoulder_pitch_link"/>
    <child link="left_shoulder_roll_link"/>
    <origin xyz="0 0.04 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.3" upper="2.8" effort="80" velocity="6"/>
    <dynamics damping="0.3" friction="0.1"/>
  </joint>
  <link name="left_shoulder_roll_link">
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="package://demo_humanoid_description/meshes/visual/left_shoulder_roll_link.dae"/></geometry><material name="grey"/></visual>
    <collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="package://demo_humanoid_description/meshes/collision/left_shoulder_roll_link.stl"/></geometry></collision>
    <inertial>
      <origin xyz="0 0 -0.03" rpy="0 0 0"/>
      <mass value="0.9"/>
      <inertia ixx="0.001087" ixy="0" ixz="0" iyy="0.001087" iyz="0" izz="0.00096"/>
    </inertial>
  </link>
  <transmission name="left_shoulder_roll_joint_trans">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="left_shoulder_roll_joint"><hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface></joint>
    <actuator name="left_shoulder_roll_joint_motor">
      <hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface>
      <mechanicalReduction>100</mechanicalReduction>
    </actuator>
  </transmission>
  <joint name="left_shoulder_yaw_joint" type="revolute">
    <parent link="left_shoulder_roll_link"/>
    <child link="left_upper_arm"/>
    <origin xyz="0 0 -0.08" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.6" upper="2.6" effort="50" velocity="6"/>
    <dynamics damping="0.3" friction="0.1"/>
  </joint>
  <link name="left_upper_arm">
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="package://demo_humanoid_description/meshes/visual/left_upper_arm.dae"/></geometry><material name="grey"/></visual>
    <collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="package://demo_humanoid_description/meshes/collision/left_upper_arm.stl"/></geometry></collision>
    <inertial>
      <origin xyz="0 0 -0.1" rpy="0 0 0"/>
      <mass value="1.7"/>
      <inertia ixx="0.007763" ixy="0" ixz="0" iyy="0.007763" iyz="0" izz="0.001813"/>
    </inertial>
  </link>
  <transmission name="left_shoulder_yaw_joint_trans">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="left_shoulder_yaw_joint"><hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface></joint>
    <actuator name="left_shoulder_yaw_joint_motor">
      <hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface>
      <mechanicalReduction>100</mechanicalReduction>
    </actuator>
  </transmission>
  <joint name="left_elbow_joint" type="revolute">
    <parent link="left_upper_arm"/>
    <child link="left_forearm"/>
    <origin xyz="0 0 -0.2" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.6" upper="-0.1" effort="50" velocity="6"/>
    <dynamics damping="0.3" friction="0.1"/>
  </joint>
  <link name="left_forearm">
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="package://demo_humanoid_description/meshes/visual/left_forearm.dae"/></geometry><material name="grey"/></visual>
    <collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="package://demo_humanoid_description/meshes/collision/left_forearm.stl"/></geometry></collision>
    <inertial>
      <origin xyz="0 0 -0.08" rpy="0 0 0"/>
      <mass value="1.2"/>
      <inertia ixx="0.00373" ixy="0" ixz="0" iyy="0.00373" iyz="0" izz="0.00098"/>
    </inertial>
  </link>
  <transmission name="left_elbow_joint_trans">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="left_elbow_joint"><hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface></joint>
    <actuator name="left_elbow_joint_motor">
      <hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface>
      <mechanicalReduction>100</mechanicalReduction>
    </actuator>
  </transmission>
  <joint name="left_wrist_yaw_joint" type="revolute">
    <parent link="left_forearm"/>
    <child link="left_wrist_yaw_link"/>
    <origin xyz="0 0 -0.18" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.8" upper="2.8" effort="20" velocity="6"/>
    <dynamics damping="0.1" friction="0.1"/>
  </joint>
  <link name="left_wrist_yaw_link">
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="package://demo_humanoid_description/meshes/visual/left_wrist_yaw_link.dae"/></geometry><material name="grey"/></visual>
    <collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="package://demo_humanoid_description/meshes/collision/left_wrist_yaw_link.stl"/></geometry></collision>
    <inertial>
      <origin xyz="0 0 -0.03" rpy="0 0 0"/>
      <mass value="0.5"/>
      <inertia ixx="0.0003083" ixy="0" ixz="0" iyy="0.0003083" iyz="0" izz="0.0002083"/>
    </inertial>
  </link>
  <transmission name="left_wrist_yaw_joint_trans">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="left_wrist_yaw_joint"><hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface></joint>
    <actuator name="left_wrist_yaw_joint_motor">
      <hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface>
      <mechanicalReduction>50</mechanicalReduction>
    </actuator>
  </transmission>
  <joint name="left_wrist_pitch_joint" type="revolute">
    <parent link="left_wrist_yaw_link"/>
    <child link="left_wrist_pitch_link"/>
    <origin xyz="0 0 -0.06" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.2" upper="1.2" effort="20" velocity="6"/>
    <dynamics damping="0.1" friction="0.1"/>
  </joint>
  <link name="left_wrist_pitch_link">
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="package://demo_humanoid_description/meshes/visual/left_wrist_pitch_link.dae"/></geometry><material name="grey"/></visual>
    <collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="package://demo_humanoid_description/meshes/collision/left_wrist_pitch_link.stl"/></geometry></collision>
    <inertial>
      <origin xyz="0 0 -0.01" rpy="0 0 0"/>
      <mass value="0.3"/>
      <inertia ixx="0.0001025" ixy="0" ixz="0" iyy="0.0001025" iyz="0" izz="0.000125"/>
    </inertial>
  </link>
  <transmission name="left_wrist_pitch_joint_trans">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="left_wrist_pitch_joint"><hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface></joint>
    <actuator name="left_wrist_pitch_joint_motor">
      <hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface>
      <mechanicalReduction>50</mechanicalReduction>
    </actuator>
  </transmission>
  <joint name="left_wrist_roll_joint" type="revolute">
    <parent link="left_wrist_pitch_link"/>
    <child link="left_hand"/>
    <origin xyz="0 0 -0.03" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-1.5" upper="1.5" effort="20" velocity="6"/>
    <dynamics damping="0.1" friction="0.1"/>
  </joint>
  <link name="left_hand">
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="package://demo_humanoid_description/meshes/visual/left_hand.dae"/></geometry><material name="grey"/></visual>
    <collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="package://demo_humanoid_description/meshes/collision/left_hand.stl"/></geometry></collision>
    <inertial>
      <origin xyz="0 0 -0.06" rpy="0 0 0"/>
      <mass value="0.45"/>
      <inertia ixx="0.000615" ixy="0" ixz="0" iyy="0.000435" iyz="0" izz="0.0003"/>
    </inertial>
  </link>
  <transmission name="left_wrist_roll_joint_trans">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="left_wrist_roll_joint"><hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface></joint>
    <actuator name="left_wrist_roll_joint_motor">
      <hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface>
      <mechanicalReduction>50</mechanicalReduction>
    </actuator>
  </transmission>
  <joint name="left_palm_joint" type="fixed">
    <parent link="left_hand"/>
    <child link="left_palm"/>
    <origin xyz="0 0 -0.12" rpy="0 0 0"/>
  </joint>
  <link name="left_palm"/>
  <joint name="right_clavicle_yaw_joint" type="revolute">
    <parent link="torso"/>
    <child link="right_clavicle"/>
    <origin xyz="0 -0.09 0.33" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.3" upper="0.3" effort="60" velocity="6"/>
    <dynamics damping="0.3" friction="0.1"/>
  </joint>
  <link name="right_clavicle">
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="package://demo_humanoid_description/meshes/visual/right_clavicle.dae"/></geometry><material name="grey"/></visual>
    <collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="package://demo_humanoid_description/meshes/collision/right_clavicle.stl"/></geometry></collision>
    <inertial>
      <origin xyz="0 -0.03 0" rpy="0 0 0"/>
      <mass value="0.6"/>
      <inertia ixx="0.0005" ixy="0" ixz="0" iyy="0.00036" iyz="0" izz="0.0005"/>
    </inertial>
  </link>
  <transmission name="right_clavicle_yaw_joint_trans">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="right_clavicle_yaw_joint"><hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface></joint>
    <actuator name="right_clavicle_yaw_joint_motor">
      <hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface>
      <mechanicalReduction>100</mechanicalReduction>
    </actuator>
  </transmission>
  <joint name="right_clavicle_roll_joint" type="revolute">
    <parent link="right_clavicle"/>
    <child link="right_scapula"/>
    <origin xyz="0 -0.06 0.02" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.4" upper="0.2" effort="60" velocity="6"/>
    <dynamics damping="0.3" friction="0.1"/>
  </joint>
  <link name="right_scapula">
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="package://demo_humanoid_description/meshes/visual/right_scapula.dae"/></geometry><material name="grey"/></visual>
    <collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="package://demo_humanoid_description/meshes/collision/right_scapula.stl"/></geometry></collision>
    <inertial>
      <origin xyz="0 -0.03 0" rpy="0 0 0"/>
      <mass value="0.5"/>
      <inertia ixx="0.0004167" ixy="0" ixz="0" iyy="0.0003" iyz="0" izz="0.0004167"/>
    </inertial>
  </link>
  <transmission name="right_clavicle_roll_joint_trans">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="right_clavicle_roll_joint"><hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface></joint>
    <actuator name="right_clavicle_roll_joint_motor">
      <hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface>
      <mechanicalReduction>100</mechanicalReduction>
    </actuator>
  </transmission>
  <joint name="right_shoulder_pitch_joint" type="revolute">
    <parent link="right_scapula"/>
    <child link="right_shoulder_pitch_link"/>
    <origin xyz="0 -0.07 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-3" upper="1.2" effort="80" velocity="6"/>
    <dynamics damping="0.3" friction="0.1"/>
  </joint>
  <link name="right_shoulder_pitch_link">
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="package://demo_humanoid_description/meshes/visual/right_shoulder_pitch_link.dae"/></geometry><material name="grey"/></visual>
    <collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="package://demo_humanoid_description/meshes/collision/right_shoulder_pitch_link.stl"/></geometry></collision>
    <inertial>
      <origin xyz="0 -0.03 0" rpy="0 0 0"/>
      <mass value="1"/>
      <inertia ixx="0.001067" ixy="0" ixz="0" iyy="0.001067" iyz="0" izz="0.001067"/>
    </inertial>
  </link>
  <transmission name="right_shoulder_pitch_joint_trans">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="right_shoulder_pitch_joint"><hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface></joint>
    <actuator name="right_shoulder_pitch_joint_motor">
      <hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface>
      <mechanicalReduction>100</mechanicalReduction>
    </actuator>
  </transmission>
  <joint name="right_shoulder_roll_joint" type="revolute">
    <parent link="right_shoulder_pitch_link"/>
    <child link="right_shoulder_roll_link"/>
    <origin xyz="0 -0.04 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-2.8" upper="0.3" effort="80" velocity="6"/>
    <dynamics damping="0.3" friction="0.1"/>
  </joint>
  <link name="right_shoulder_roll_link">
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="package://demo_humanoid_description/meshes/visual/right_shoulder_roll_link.dae"/></geometry><material name="grey"/></visual>
    <collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="package://demo_humanoid_description/meshes/collision/right_shoulder_roll_link.stl"/></geometry></collision>
    <inertial>
      <origin xyz="0 0 -0.03" rpy="0 0 0"/>
      <mass value="0.9"/>
      <inertia ixx="0.001087" ixy="0" ixz="0" iyy="0.001087" iyz="0" izz="0.00096"/>
    </inertial>
  </link>
  <transmission name="right_shoulder_roll_joint_trans">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="right_shoulder_roll_joint"><hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface></joint>
    <actuator name="right_shoulder_roll_joint_motor">
      <hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface>
      <mechanicalReduction>100</mechanicalReduction>
    </actuator>
  </transmission>
  <joint name="right_shoulder_yaw_joint" type="revolute">
    <parent link="right_shoulder_roll_link"/>
    <child link="right_upper_arm"/>
    <origin xyz="0 0 -0.08" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.6" upper="2.6" effort="50" velocity="6"/>
    <dynamics damping="0.3" friction="0.1"/>
  </joint>
  <link name="right_upper_arm">
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="package://demo_humanoid_description/meshes/visual/right_upper_arm.dae"/></geometry><material name="grey"/></visual>
    <collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="package://demo_humanoid_description/meshes/collision/right_upper_arm.stl"/></geometry></collision>
    <inertial>
      <origin xyz="0 0 -0.1" rpy="0 0 0"/>
      <mass value="1.7"/>
      <inertia ixx="0.007763" ixy="0" ixz="0" iyy="0.007763" iyz="0" izz="0.001813"/>
    </inertial>
  </link>
  <transmission name="right_shoulder_yaw_joint_trans">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="right_shoulder_yaw_joint"><hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface></joint>
    <actuator name="right_shoulder_yaw_joint_motor">
      <hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface>
      <mechanicalReduction>100</mechanicalReduction>
    </actuator>
  </transmission>
  <joint name="right_elbow_joint" type="revolute">
    <parent link="right_upper_arm"/>
    <child link="right_forearm"/>
    <origin xyz="0 0 -0.2" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.6" upper="-0.1" effort="50" velocity="6"/>
    <dynamics damping="0.3" friction="0.1"/>
  </joint>
  <link name="right_forearm">
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="package://demo_humanoid_description/meshes/visual/right_forearm.dae"/></geometry><material name="grey"/></visual>
    <collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="package://demo_humanoid_description/meshes/collision/right_forearm.stl"/></geometry></collision>
    <inertial>
      <origin xyz="0 0 -0.08" rpy="0 0 0"/>
      <mass value="1.2"/>
      <inertia ixx="0.00373" ixy="0" ixz="0" iyy="0.00373" iyz="0" izz="0.00098"/>
    </inertial>
  </link>
  <transmission name="right_elbow_joint_trans">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="right_elbow_joint"><hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface></joint>
    <actuator name="right_elbow_joint_motor">
      <hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface>
      <mechanicalReduction>100</mechanicalReduction>
    </actuator>
  </transmission>
  <joint name="right_wrist_yaw_joint" type="revolute">
    <parent link="right_forearm"/>
    <child link="right_wrist_yaw_link"/>
    <origin xyz="0 0 -0.18" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.8" upper="2.8" effort="20" velocity="6"/>
    <dynamics damping="0.1" friction="0.1"/>
  </joint>
  <link name="right_wrist_yaw_link">
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="package://demo_humanoid_description/meshes/visual/right_wrist_yaw_link.dae"/></geometry><material name="grey"/></visual>
    <collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="package://demo_humanoid_description/meshes/collision/right_wrist_yaw_link.stl"/></geometry></collision>
    <inertial>
      <origin xyz="0 0 -0.03" rpy="0 0 0"/>
      <mass value="0.5"/>
      <inertia ixx="0.0003083" ixy="0" ixz="0" iyy="0.0003083" iyz="0" izz="0.0002083"/>
    </inertial>
  </link>
  <transmission name="right_wrist_yaw_joint_trans">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="right_wrist_yaw_joint"><hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface></joint>
    <actuator name="right_wrist_yaw_joint_motor">
      <hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface>
      <mechanicalReduction>50</mechanicalReduction>
    </actuator>
  </transmission>
  <joint name="right_wrist_pitch_joint" type="revolute">
    <parent link="right_wrist_yaw_link"/>
    <child link="right_wrist_pitch_link"/>
    <origin xyz="0 0 -0.06" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.2" upper="1.2" effort="20" velocity="6"/>
    <dynamics damping="0.1" friction="0.1"/>
  </joint>
  <link name="right_wrist_pitch_link">
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="package://demo_humanoid_description/meshes/visual/right_wrist_pitch_link.dae"/></geometry><material name="grey"/></visual>
    <collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="package://demo_humanoid_description/meshes/collision/right_wrist_pitch_link.stl"/></geometry></collision>
    <inertial>
      <origin xyz="0 0 -0.01" rpy="0 0 0"/>
      <mass value="0.3"/>
      <inertia ixx="0.0001025" ixy="0" ixz="0" iyy="0.0001025" iyz="0" izz="0.000125"/>
    </inertial>
  </link>
  <transmission name="right_wrist_pitch_joint_trans">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="right_wrist_pitch_joint"><hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface></joint>
    <actuator name="right_wrist_pitch_joint_motor">
      <hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface>
      <mechanicalReduction>50</mechanicalReduction>
    </actuator>
  </transmission>
  <joint name="right_wrist_roll_joint" type="revolute">
    <parent link="right_wrist_pitch_link"/>
    <child link="right_hand"/>
    <origin xyz="0 0 -0.03" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-1.5" upper="1.5" effort="20" velocity="6"/>
    <dynamics damping="0.1" friction="0.1"/>
  </joint>
  <link name="right_hand">
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="package://demo_humanoid_description/meshes/visual/right_hand.dae"/></geometry><material name="grey"/></visual>
    <collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="package://demo_humanoid_description/meshes/collision/right_hand.stl"/></geometry></collision>
    <inertial>
      <origin xyz="0 0 -0.06" rpy="0 0 0"/>
      <mass value="0.45"/>
      <inertia ixx="0.000615" ixy="0" ixz="0" iyy="0.000435" iyz="0" izz="0.0003"/>
    </inertial>
  </link>
  <transmission name="right_wrist_roll_joint_trans">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="right_wrist_roll_joint"><hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface></joint>
    <actuator name="right_wrist_roll_joint_motor">
      <hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface>
      <mechanicalReduction>50</mechanicalReduction>
    </actuator>
  </transmission>
  <joint name="right_palm_joint" type="fixed">
    <parent link="right_hand"/>
    <child link="right_palm"/>
    <origin xyz="0 0 -0.12" rpy="0 0 0"/>
  </joint>
  <link name="right_palm"/>
  <joint name="left_thumb_joint" type="revolute">
    <parent link="left_hand"/>
    <child link="left_thumb"/>
    <origin xyz="0.025 0.01 -0.06" rpy="0.3 -0.2 0.5"/>
    <axis xyz="1 0 0"/>
    <limit lower="0" upper="1.2" effort="2" velocity="3"/>
    <dynamics damping="0.01" friction="0.01"/>
  </joint>
  <link name="left_thumb">
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="package://demo_humanoid_description/meshes/visual/left_thumb.dae"/></geometry><material name="grey"/></visual>
    <collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="package://demo_humanoid_description/meshes/collision/left_thumb.stl"/></geometry></collision>
    <inertial>
      <origin xyz="0 0 -0.02" rpy="0 0 0"/>
      <mass value="0.04"/>
      <inertia ixx="7.5e-06" ixy="0" ixz="0" iyy="7.5e-06" iyz="0" izz="1.5e-06"/>
    </inertial>
  </link>
  <joint name="right_index_joint" type="revolute">
    <parent link="right_hand"/>
    <child link="right_index"/>
    <origin xyz="0.02 0 -0.1" rpy="0.1 0.15 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="0" upper="1.5" effort="2" velocity="3"/>
    <dynamics damping="0.01" friction="0.01"/>
  </joint>
  <link name="right_index">
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="package://demo_humanoid_description/meshes/visual/right_index.dae"/></geometry><material name="grey"/></visual>
    <collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="package://demo_humanoid_description/meshes/collision/right_index.stl"/></geometry></collision>
    <inertial>
      <origin xyz="0 0 -0.02" rpy="0 0 0"/>
      <mass value="0.03"/>
      <inertia ixx="4.562e-06" ixy="0" ixz="0" iyy="4.562e-06" iyz="0" izz="1.125e-06"/>
    </inertial>
  </link>
  <joint name="right_index_distal_joint" type="revolute">
    <parent link="right_index"/>
    <child link="right_index_distal"/>
    <origin xyz="0 0 -0.04" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="0" upper="1.3" effort="1" velocity="3"/>
    <dynamics damping="0.01" friction="0.01"/>
    <mimic joint="right_index_joint" multiplier="0.8" offset="0.1"/>
  </joint>
  <link name="right_index_distal">
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="package://demo_humanoid_description/meshes/visual/right_index_distal.dae"/></geometry><material name="grey"/></visual>
    <collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="package://demo_humanoid_description/meshes/collision/right_index_distal.stl"/></geometry></collision>
    <inertial>
      <origin xyz="0 0 -0.015" rpy="0 0 0"/>
      <mass value="0.02"/>
      <inertia ixx="1.74e-06" ixy="0" ixz="0" iyy="1.74e-06" iyz="0" izz="4.8e-07"/>
    </inertial>
  </link>
  <gazebo reference="imu_link"><sensor name="imu" type="imu"><update_rate>500</update_rate></sensor></gazebo>
</robot>
