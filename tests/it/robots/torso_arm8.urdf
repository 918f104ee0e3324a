<?xml version="1.0"?>
<!-- A mobile manipulator: a base on two wheels with a laser, a prismatic torso
     lift carrying a pan-tilt head and a 7-joint arm (continuous roll joints)
     with a force-torque sensor and a two-finger gripper, laid out as vendors
     ship their descriptions: written for rmuq's tests, not any product. -->
<robot name="demo_torso_arm8">
  <material name="grey"><color rgba="0.6 0.6 0.6 1"/></material>
  <material name="white"><color rgba="0.95 0.95 0.95 1"/></material>
  <material name="black"><color rgba="0.1 0.1 0.1 1"/></material>
  <link name="base_link">
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="package://demo_mobile_description/meshes/visual/base_link.dae"/></geometry><material name="grey"/></visual>
    <collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="package://demo_mobile_description/meshes/collision/base_link.stl"/></geometry></collision>
    <inertial>
      <origin xyz="-0.04 0 0.14" rpy="0 0 0"/>
      <mass value="60"/>
      <inertia ixx="1.7" ixy="0" ixz="0" iyy="1.963" iyz="0" izz="2.762"/>
    </inertial>
  </link>
  <joint name="l_wheel_joint" type="continuous">
    <parent link="base_link"/>
    <child link="l_wheel_link"/>
    <origin xyz="0.0012 0.19 0.0653" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit effort="8.85" velocity="17.4"/>
    <dynamics damping="1" friction="0.5"/>
  </joint>
  <link name="l_wheel_link">
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="package://demo_mobile_description/meshes/visual/l_wheel_link.dae"/></geometry><material name="black"/></visual>
    <collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="package://demo_mobile_description/meshes/collision/l_wheel_link.stl"/></geometry></collision>
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="4.3"/>
      <inertia ixx="0.004613" ixy="0" ixz="0" iyy="0.008079" iyz="0" izz="0.004613"/>
    </inertial>
  </link>
  <transmission name="l_wheel_joint_trans">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="l_wheel_joint"><hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface></joint>
    <actuator name="l_wheel_joint_motor">
      <hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface>
      <mechanicalReduction>1</mechanicalReduction>
    </actuator>
  </transmission>
  <joint name="r_wheel_joint" type="continuous">
    <parent link="base_link"/>
    <child link="r_wheel_link"/>
    <origin xyz="0.0012 -0.19 0.0653" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit effort="8.85" velocity="17.4"/>
    <dynamics damping="1" friction="0.5"/>
  </joint>
  <link name="r_wheel_link">
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="package://demo_mobile_description/meshes/visual/r_wheel_link.dae"/></geometry><material name="black"/></visual>
    <collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="package://demo_mobile_description/meshes/collision/r_wheel_link.stl"/></geometry></collision>
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="4.3"/>
      <inertia ixx="0.004613" ixy="0" ixz="0" iyy="0.008079" iyz="0" izz="0.004613"/>
    </inertial>
  </link>
  <transmission name="r_wheel_joint_trans">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="r_wheel_joint"><hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface></joint>
    <actuator name="r_wheel_joint_motor">
      <hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface>
      <mechanicalReduction>1</mechanicalReduction>
    </actuator>
  </transmission>
  <joint name="base_laser_joint" type="fixed">
    <parent link="base_link"/>
    <child link="laser_link"/>
    <origin xyz="0.235 0 0.2878" rpy="0 0 0"/>
  </joint>
  <link name="laser_link">
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="package://demo_mobile_description/meshes/visual/laser_link.dae"/></geometry><material name="black"/></visual>
    <collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="package://demo_mobile_description/meshes/collision/laser_link.stl"/></geometry></collision>
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.16"/>
      <inertia ixx="9.867e-05" ixy="0" ixz="0" iyy="9.867e-05" iyz="0" izz="6.667e-05"/>
    </inertial>
  </link>
  <joint name="torso_lift_joint" type="prismatic">
    <parent link="base_link"/>
    <child link="torso_lift_link"/>
    <origin xyz="-0.086875 0 0.37743" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="0" upper="0.386" effort="450" velocity="0.1"/>
    <safety_controller soft_lower_limit="0" soft_upper_limit="0.373" k_position="1000" k_velocity="100000"/>
    <dynamics damping="100" friction="20"/>
  </joint>
  <link name="torso_lift_link">
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="package://demo_mobile_description/meshes/visual/torso_lift_link.dae"/></geometry><material name="white"/></visual>
    <collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="package://demo_mobile_description/meshes/collision/torso_lift_link.stl"/></geometry></collision>
    <inertial>
      <origin xyz="-0.0013 -0.0009 0.2935" rpy="0 0 0"/>
      <mass value="10.8"/>
      <inertia ixx="0.3365" ixy="0.0001" ixz="-0.0001" iyy="0.3354" iyz="0.0002" izz="0.0943"/>
    </inertial>
  </link>
  <transmission name="torso_lift_joint_trans">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="torso_lift_joint"><hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface></joint>
    <actuator name="torso_lift_joint_motor">
      <hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface>
      <mechanicalReduction>1</mechanicalReduction>
    </actuator>
  </transmission>
  <joint name="head_pan_joint" type="revolute">
    <parent link="torso_lift_link"/>
    <child link="head_pan_link"/>
    <origin xyz="0.053125 0 0.603001" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.57" upper="1.57" effort="0.32" velocity="1.57"/>
    <dynamics damping="0.2" friction="0.1"/>
  </joint>
  <link name="head_pan_link">
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="package://demo_mobile_description/meshes/visual/head_pan_link.dae"/></geometry><material name="grey"/></visual>
    <collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="package://demo_mobile_description/meshes/collision/head_pan_link.stl"/></geometry></collision>
    <inertial>
      <origin xyz="0.0321 0.0161 0.039" rpy="0 0 0"/>
      <mass value="2.27"/>
      <inertia ixx="0.0129" ixy="0.0002" ixz="0.0007" iyy="0.0095" iyz="-0.0001" izz="0.0184"/>
    </inertial>
  </link>
  <joint name="head_tilt_joint" type="revolute">
    <parent link="head_pan_link"/>
    <child link="head_tilt_link"/>
    <origin xyz="0.14253 0 0.057999" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-0.76" upper="1.45" effort="0.68" velocity="1.57"/>
    <dynamics damping="0.2" friction="0.1"/>
  </joint>
  <link name="head_tilt_link">
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="package://demo_mobile_description/meshes/visual/head_tilt_link.dae"/></geometry><material name="grey"/></visual>
    <collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="package://demo_mobile_description/meshes/collision/head_tilt_link.stl"/></geometry></collision>
    <inertial>
      <origin xyz="0.0081 0.0025 0.0113" rpy="0 0 0"/>
      <mass value="0.92"/>
      <inertia ixx="0.0045" ixy="0" ixz="0.0001" iyy="0.0017" iyz="0" izz="0.0047"/>
    </inertial>
  </link>
  <joint name="head_camera_joint" type="fixed">
    <parent link="head_tilt_link"/>
    <child link="head_camera_link"/>
    <origin xyz="0.055 0 0.0225" rpy="0 0 0"/>
  </joint>
  <link name="head_camera_link"/>
  <transmission name="head_pan_joint_trans">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="head_pan_joint"><hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface></joint>
    <actuator name="head_pan_joint_motor">
      <hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface>
      <mechanicalReduction>1</mechanicalReduction>
    </actuator>
  </transmission>
  <transmission name="head_tilt_joint_trans">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="head_tilt_joint"><hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface></joint>
    <actuator name="head_tilt_joint_motor">
      <hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface>
      <mechanicalReduction>1</mechanicalReduction>
    </actuator>
  </transmission>
  <joint name="shoulder_pan_joint" type="revolute">
    <parent link="torso_lift_link"/>
    <child link="shoulder_pan_link"/>
    <origin xyz="0.119525 0 0.34858" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.6056" upper="1.6056" effort="33.82" velocity="1.5"/>
    <dynamics damping="1" friction="0.5"/>
  </joint>
  <link name="shoulder_pan_link">
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="package://demo_mobile_description/meshes/visual/shoulder_pan_link.dae"/></geometry><material name="grey"/></visual>
    <collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="package://demo_mobile_description/meshes/collision/shoulder_pan_link.stl"/></geometry></collision>
    <inertial>
      <origin xyz="0.0927 -0.0056 0.0564" rpy="0 0 0"/>
      <mass value="2.5587"/>
      <inertia ixx="0.0043" ixy="0" ixz="0" iyy="0.0087" iyz="0" izz="0.0087"/>
    </inertial>
  </link>
  <transmission name="shoulder_pan_joint_trans">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="shoulder_pan_joint"><hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface></joint>
    <actuator name="shoulder_pan_joint_motor">
      <hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface>
      <mechanicalReduction>1</mechanicalReduction>
    </actuator>
  </transmission>
  <joint name="shoulder_lift_joint" type="revolute">
    <parent link="shoulder_pan_link"/>
    <child link="shoulder_lift_link"/>
    <origin xyz="0.117 0 0.06" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.221" upper="1.518" effort="131.76" velocity="1.5"/>
    <dynamics damping="1" friction="0.5"/>
  </joint>
  <link name="shoulder_lift_link">
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="package://demo_mobile_description/meshes/visual/shoulder_lift_link.dae"/></geometry><material name="grey"/></visual>
    <collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="package://demo_mobile_description/meshes/collision/shoulder_lift_link.stl"/></geometry></collision>
    <inertial>
      <origin xyz="0.1432 0.0072 -0.0001" rpy="0 0 0"/>
      <mass value="2.6615"/>
      <inertia ixx="0.0028" ixy="0" ixz="0" iyy="0.0111" iyz="0" izz="0.0112"/>
    </inertial>
  </link>
  <transmission name="shoulder_lift_joint_trans">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="shoulder_lift_joint"><hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface></joint>
    <actuator name="shoulder_lift_joint_motor">
      <hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface>
      <mechanicalReduction>1</mechanicalReduction>
    </actuator>
  </transmission>
  <joint name="upperarm_roll_joint" type="continuous">
    <parent link="shoulder_lift_link"/>
    <child link="upperarm_roll_link"/>
    <origin xyz="0.219 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit effort="76.94" velocity="1.5"/>
    <dynamics damping="5" friction="0.5"/>
  </joint>
  <link name="upperarm_roll_link">
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="package://demo_mobile_description/meshes/visual/upperarm_roll_link.dae"/></geometry><material name="grey"/></visual>
    <collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="package://demo_mobile_description/meshes/collision/upperarm_roll_link.stl"/></geometry></collision>
    <inertial>
      <origin xyz="0.1165 0.0014 0" rpy="0 0 0"/>
      <mass value="2.3311"/>
      <inertia ixx="0.0019" ixy="0" ixz="0" iyy="0.0045" iyz="0" izz="0.0047"/>
    </inertial>
  </link>
  <transmission name="upperarm_roll_joint_trans">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="upperarm_roll_joint"><hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface></joint>
    <actuator name="upperarm_roll_joint_motor">
      <hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface>
      <mechanicalReduction>1</mechanicalReduction>
    </actuator>
  </transmission>
  <joint name="elbow_flex_joint" type="revolute">
    <parent link="upperarm_roll_link"/>
    <child link="elbow_flex_link"/>
    <origin xyz="0.133 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.251" upper="2.251" effort="66.18" velocity="1.5"/>
    <dynamics damping="1" friction="0.5"/>
  </joint>
  <link name="elbow_flex_link">
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="package://demo_mobile_description/meshes/visual/elbow_flex_link.dae"/></geometry><material name="grey"/></visual>
    <collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="package://demo_mobile_description/meshes/collision/elbow_flex_link.stl"/></geometry></collision>
    <inertial>
      <origin xyz="0.1279 0.0073 0" rpy="0 0 0"/>
      <mass value="2.1299"/>
      <inertia ixx="0.0024" ixy="0" ixz="0" iyy="0.0082" iyz="0" izz="0.0084"/>
    </inertial>
  </link>
  <transmission name="elbow_flex_joint_trans">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="elbow_flex_joint"><hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface></joint>
    <actuator name="elbow_flex_joint_motor">
      <hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface>
      <mechanicalReduction>1</mechanicalReduction>
    </actuator>
  </transmission>
  <joint name="forearm_roll_joint" type="continuous">
    <parent link="elbow_flex_link"/>
    <child link="forearm_roll_link"/>
    <origin xyz="0.197 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit effort="29.35" velocity="1.5"/>
    <dynamics damping="5" friction="0.5"/>
  </joint>
  <link name="forearm_roll_link">
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="package://demo_mobile_description/meshes/visual/forearm_roll_link.dae"/></geometry><material name="grey"/></visual>
    <collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="package://demo_mobile_description/meshes/collision/forearm_roll_link.stl"/></geometry></collision>
    <inertial>
      <origin xyz="0.1097 -0.0266 0" rpy="0 0 0"/>
      <mass value="1.6563"/>
      <inertia ixx="0.0016" ixy="0" ixz="0" iyy="0.003" iyz="0" izz="0.0035"/>
    </inertial>
  </link>
  <transmission name="forearm_roll_joint_trans">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="forearm_roll_joint"><hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface></joint>
    <actuator name="forearm_roll_joint_motor">
      <hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface>
      <mechanicalReduction>1</mechanicalReduction>
    </actuator>
  </transmission>
  <joint name="wrist_flex_joint" type="revolute">
    <parent link="forearm_roll_link"/>
    <child link="wrist_flex_link"/>
    <origin xyz="0.1245 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.16" upper="2.16" effort="25.7" velocity="1.5"/>
    <dynamics damping="1" friction="0.5"/>
  </joint>
  <link name="wrist_flex_link">
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="package://demo_mobile_description/meshes/visual/wrist_flex_link.dae"/></geometry><material name="grey"/></visual>
    <collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="package://demo_mobile_description/meshes/collision/wrist_flex_link.stl"/></geometry></collision>
    <inertial>
      <origin xyz="0.0882 0.0009 -0.0001" rpy="0 0 0"/>
      <mass value="1.725"/>
      <inertia ixx="0.0018" ixy="0" ixz="0" iyy="0.0042" iyz="0" izz="0.0042"/>
    </inertial>
  </link>
  <transmission name="wrist_flex_joint_trans">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="wrist_flex_joint"><hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface></joint>
    <actuator name="wrist_flex_joint_motor">
      <hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface>
      <mechanicalReduction>1</mechanicalReduction>
    </actuator>
  </transmission>
  <joint name="wrist_roll_joint" type="continuous">
    <parent link="wrist_flex_link"/>
    <child link="wrist_roll_link"/>
    <origin xyz="0.1385 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit effort="7.36" velocity="1.5"/>
    <dynamics damping="5" friction="0.5"/>
  </joint>
  <link name="wrist_roll_link">
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="package://demo_mobile_description/meshes/visual/wrist_roll_link.dae"/></geometry><material name="grey"/></visual>
    <collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="package://demo_mobile_description/meshes/collision/wrist_roll_link.stl"/></geometry></collision>
    <inertial>
      <origin xyz="0.0095 0.0004 -0.0002" rpy="0 0 0"/>
      <mass value="0.1354"/>
      <inertia ixx="0.0001" ixy="0" ixz="0" iyy="0.0001" iyz="0" izz="0.0001"/>
    </inertial>
  </link>
  <transmission name="wrist_roll_joint_trans">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="wrist_roll_joint"><hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface></joint>
    <actuator name="wrist_roll_joint_motor">
      <hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface>
      <mechanicalReduction>1</mechanicalReduction>
    </actuator>
  </transmission>
  <joint name="flange_joint" type="fixed">
    <parent link="wrist_roll_link"/>
    <child link="flange"/>
    <origin xyz="0.02 0 0" rpy="0 1.5707963267948966 0"/>
  </joint>
  <link name="flange"/>
  <joint name="ft_sensor_joint" type="fixed">
    <parent link="flange"/>
    <child link="ft_sensor"/>
    <origin xyz="0 0 0" rpy="0 0 0.7853981633974483"/>
  </joint>
  <link name="ft_sensor">
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="package://demo_mobile_description/meshes/visual/ft_sensor.dae"/></geometry><material name="black"/></visual>
    <collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="package://demo_mobile_description/meshes/collision/ft_sensor.stl"/></geometry></collision>
    <inertial>
      <origin xyz="0 0 0.0165" rpy="0 0 0"/>
      <mass value="0.3"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/>
    </inertial>
  </link>
  <joint name="hand_joint" type="fixed">
    <parent link="ft_sensor"/>
    <child link="hand"/>
    <origin xyz="0 0 0.033" rpy="0 0 -0.7853981633974483"/>
  </joint>
  <link name="hand">
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="package://demo_mobile_description/meshes/visual/hand.dae"/></geometry><material name="white"/></visual>
    <collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="package://demo_mobile_description/meshes/collision/hand.stl"/></geometry></collision>
    <inertial>
      <origin xyz="-0.01 0 0.03" rpy="0 0 0"/>
      <mass value="0.73"/>
      <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.0025" iyz="0.0001" izz="0.0017"/>
    </inertial>
  </link>
  <joint name="finger_joint1" type="prismatic">
    <parent link="hand"/>
    <child link="finger_left"/>
    <origin xyz="0 0 0.0584" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="0" upper="0.04" effort="70" velocity="0.2"/>
    <dynamics damping="0.3" friction="1"/>
  </joint>
  <link name="finger_left">
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="package://demo_mobile_description/meshes/visual/finger_left.dae"/></geometry><material name="black"/></visual>
    <collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="package://demo_mobile_description/meshes/collision/finger_left.stl"/></geometry></collision>
    <inertial>
      <origin xyz="0 0.0145 0.0228" rpy="0 0 0"/>
      <mass value="0.015"/>
      <inertia ixx="2.375e-06" ixy="0" ixz="0" iyy="2.375e-06" iyz="0" izz="7.5e-07"/>
    </inertial>
  </link>
  <joint name="finger_joint2" type="prismatic">
    <parent link="hand"/>
    <child link="finger_right"/>
    <origin xyz="0 0 0.0584" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="0" upper="0.04" effort="70" velocity="0.2"/>
    <dynamics damping="0.3" friction="1"/>
    <mimic joint="finger_joint1"/>
  </joint>
  <link name="finger_right">
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="package://demo_mobile_description/meshes/visual/finger_right.dae"/></geometry><material name="black"/></visual>
    <collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="package://demo_mobile_description/meshes/collision/finger_right.stl"/></geometry></collision>
    <inertial>
      <origin xyz="0 -0.0145 0.0228" rpy="0 0 0"/>
      <mass value="0.015"/>
      <inertia ixx="2.375e-06" ixy="0" ixz="0" iyy="2.375e-06" iyz="0" izz="7.5e-07"/>
    </inertial>
  </link>
  <joint name="tcp_joint" type="fixed">
    <parent link="hand"/>
    <child link="tcp"/>
    <origin xyz="0 0 0.1034" rpy="0 0 0"/>
  </joint>
  <link name="tcp"/>
  <joint name="camera_joint" type="fixed">
    <parent link="hand"/>
    <child link="camera_link"/>
    <origin xyz="0.05 0 0.03" rpy="0 -1.5707963267948966 0"/>
  </joint>
  <link name="camera_link"/>
  <joint name="camera_optical_joint" type="fixed">
    <parent link="camera_link"/>
    <child link="camera_optical_frame"/>
    <origin xyz="0 0 0" rpy="-1.5707963267948966 0 -1.5707963267948966"/>
  </joint>
  <link name="camera_optical_frame"/>
  <transmission name="finger_joint1_trans">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="finger_joint1"><hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface></joint>
    <actuator name="finger_joint1_motor">
      <hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface>
      <mechanicalReduction>1</mechanicalReduction>
    </actuator>
  </transmission>
  <gazebo reference="ft_sensor_joint"><provideFeedback>true</provideFeedback><disableFixedJointLumping>true</disableFixedJointLumping></gazebo>
</robot>
