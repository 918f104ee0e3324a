<?xml version="1.0"?>
<!-- gripper_arm7.urdf with every moving joint off the chain replaced, by hand,
     by a fixed joint whose origin includes the position it is locked at
     (finger_joint1 0.03; a mimic joint at multiplier * leader + offset): written
     for rmuq's tests, not any product. -->
<robot name="demo_gripper_arm7_merged">
  <material name="grey"><color rgba="0.6 0.6 0.6 1"/></material>
  <material name="white"><color rgba="0.95 0.95 0.95 1"/></material>
  <material name="black"><color rgba="0.1 0.1 0.1 1"/></material>
  <link name="base_link">
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="package://demo_arm7_description/meshes/visual/base_link.dae"/></geometry><material name="grey"/></visual>
    <collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="package://demo_arm7_description/meshes/collision/base_link.stl"/></geometry></collision>
    <inertial>
      <origin xyz="-0.03 0 0.05" rpy="0 0 0"/>
      <mass value="4"/>
      <inertia ixx="0.01813" ixy="0" ixz="0" iyy="0.01813" iyz="0" izz="0.02667"/>
    </inertial>
  </link>
  <joint name="joint1" type="revolute">
    <parent link="base_link"/>
    <child link="link1"/>
    <origin xyz="0 0 0.34" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.9" upper="2.9" effort="87" velocity="2.3"/>
    <dynamics damping="0.5" friction="0.4"/>
  </joint>
  <link name="link1">
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="package://demo_arm7_description/meshes/visual/link1.dae"/></geometry><material name="grey"/></visual>
    <collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="package://demo_arm7_description/meshes/collision/link1.stl"/></geometry></collision>
    <inertial>
      <origin xyz="0 -0.03 -0.07" rpy="0 0 0"/>
      <mass value="3.2"/>
      <inertia ixx="0.01579" ixy="0" ixz="0" iyy="0.01579" iyz="0" izz="0.00576"/>
    </inertial>
  </link>
  <transmission name="joint1_trans">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="joint1"><hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface></joint>
    <actuator name="joint1_motor">
      <hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface>
      <mechanicalReduction>100</mechanicalReduction>
    </actuator>
  </transmission>
  <joint name="joint2" type="revolute">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="0 0 0" rpy="-1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.76" upper="1.76" effort="87" velocity="2.3"/>
    <dynamics damping="0.5" friction="0.4"/>
  </joint>
  <link name="link2">
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="package://demo_arm7_description/meshes/visual/link2.dae"/></geometry><material name="grey"/></visual>
    <collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="package://demo_arm7_description/meshes/collision/link2.stl"/></geometry></collision>
    <inertial>
      <origin xyz="0 -0.07 0.03" rpy="0 0 0"/>
      <mass value="3.1"/>
      <inertia ixx="0.01529" ixy="0" ixz="0" iyy="0.00558" iyz="0" izz="0.01529"/>
    </inertial>
  </link>
  <transmission name="joint2_trans">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="joint2"><hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface></joint>
    <actuator name="joint2_motor">
      <hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface>
      <mechanicalReduction>100</mechanicalReduction>
    </actuator>
  </transmission>
  <joint name="joint3" type="revolute">
    <parent link="link2"/>
    <child link="link3"/>
    <origin xyz="0 -0.4 0" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.9" upper="2.9" effort="87" velocity="2.3"/>
    <dynamics damping="0.4" friction="0.3"/>
  </joint>
  <link name="link3">
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="package://demo_arm7_description/meshes/visual/link3.dae"/></geometry><material name="grey"/></visual>
    <collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="package://demo_arm7_description/meshes/collision/link3.stl"/></geometry></collision>
    <inertial>
      <origin xyz="0.04 0.03 -0.07" rpy="0 0 0"/>
      <mass value="2.6"/>
      <inertia ixx="0.01063" ixy="0" ixz="0" iyy="0.01063" iyz="0" izz="0.003933"/>
    </inertial>
  </link>
  <transmission name="joint3_trans">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="joint3"><hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface></joint>
    <actuator name="joint3_motor">
      <hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface>
      <mechanicalReduction>100</mechanicalReduction>
    </actuator>
  </transmission>
  <joint name="joint4" type="revolute">
    <parent link="link3"/>
    <child link="link4"/>
    <origin xyz="0.075 0 0" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.07" upper="-0.07" effort="87" velocity="2.3"/>
    <dynamics damping="0.4" friction="0.3"/>
  </joint>
  <link name="link4">
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="package://demo_arm7_description/meshes/visual/link4.dae"/></geometry><material name="grey"/></visual>
    <collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="package://demo_arm7_description/meshes/collision/link4.stl"/></geometry></collision>
    <inertial>
      <origin xyz="-0.04 0.08 0.03" rpy="0 0 0"/>
      <mass value="2.5"/>
      <inertia ixx="0.01022" ixy="0" ixz="0" iyy="0.003781" iyz="0" izz="0.01022"/>
    </inertial>
  </link>
  <transmission name="joint4_trans">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="joint4"><hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface></joint>
    <actuator name="joint4_motor">
      <hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface>
      <mechanicalReduction>100</mechanicalReduction>
    </actuator>
  </transmission>
  <joint name="joint5" type="revolute">
    <parent link="link4"/>
    <child link="link5"/>
    <origin xyz="-0.075 0.39 0" rpy="-1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.9" upper="2.9" effort="12" velocity="2.3"/>
    <dynamics damping="0.2" friction="0.2"/>
  </joint>
  <link name="link5">
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="package://demo_arm7_description/meshes/visual/link5.dae"/></geometry><material name="grey"/></visual>
    <collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="package://demo_arm7_description/meshes/collision/link5.stl"/></geometry></collision>
    <inertial>
      <origin xyz="0 0.04 -0.11" rpy="0 0 0"/>
      <mass value="1.9"/>
      <inertia ixx="0.01108" ixy="0" ixz="0" iyy="0.01108" iyz="0" izz="0.002375"/>
    </inertial>
  </link>
  <transmission name="joint5_trans">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="joint5"><hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface></joint>
    <actuator name="joint5_motor">
      <hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface>
      <mechanicalReduction>50</mechanicalReduction>
    </actuator>
  </transmission>
  <joint name="joint6" type="revolute">
    <parent link="link5"/>
    <child link="link6"/>
    <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.02" upper="3.75" effort="12" velocity="2.3"/>
    <dynamics damping="0.2" friction="0.2"/>
  </joint>
  <link name="link6">
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="package://demo_arm7_description/meshes/visual/link6.dae"/></geometry><material name="grey"/></visual>
    <collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="package://demo_arm7_description/meshes/collision/link6.stl"/></geometry></collision>
    <inertial>
      <origin xyz="0.05 -0.01 0.01" rpy="0 0 0"/>
      <mass value="1.4"/>
      <inertia ixx="0.001417" ixy="0" ixz="0" iyy="0.002389" iyz="0" izz="0.002389"/>
    </inertial>
  </link>
  <transmission name="joint6_trans">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="joint6"><hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface></joint>
    <actuator name="joint6_motor">
      <hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface>
      <mechanicalReduction>50</mechanicalReduction>
    </actuator>
  </transmission>
  <joint name="joint7" type="revolute">
    <parent link="link6"/>
    <child link="link7"/>
    <origin xyz="0.09 0 0" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.9" upper="2.9" effort="12" velocity="2.3"/>
    <dynamics damping="0.1" friction="0.1"/>
  </joint>
  <link name="link7">
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="package://demo_arm7_description/meshes/visual/link7.dae"/></geometry><material name="grey"/></visual>
    <collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="package://demo_arm7_description/meshes/collision/link7.stl"/></geometry></collision>
    <inertial>
      <origin xyz="0.005 0.005 0.07" rpy="0 0 0"/>
      <mass value="0.55"/>
      <inertia ixx="0.0005133" ixy="0" ixz="0" iyy="0.0005133" iyz="0" izz="0.00044"/>
    </inertial>
  </link>
  <transmission name="joint7_trans">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="joint7"><hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface></joint>
    <actuator name="joint7_motor">
      <hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface>
      <mechanicalReduction>50</mechanicalReduction>
    </actuator>
  </transmission>
  <joint name="flange_joint" type="fixed">
    <parent link="link7"/>
    <child link="flange"/>
    <origin xyz="0 0 0.11" rpy="0 0 0"/>
  </joint>
  <link name="flange"/>
  <joint name="ft_sensor_joint" type="fixed">
    <parent link="flange"/>
    <child link="ft_sensor"/>
    <origin xyz="0 0 0" rpy="0 0 0.7853981633974483"/>
  </joint>
  <link name="ft_sensor">
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="package://demo_arm7_description/meshes/visual/ft_sensor.dae"/></geometry><material name="black"/></visual>
    <collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="package://demo_arm7_description/meshes/collision/ft_sensor.stl"/></geometry></collision>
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
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="package://demo_arm7_description/meshes/visual/hand.dae"/></geometry><material name="white"/></visual>
    <collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="package://demo_arm7_description/meshes/collision/hand.stl"/></geometry></collision>
    <inertial>
      <origin xyz="-0.01 0 0.03" rpy="0 0 0"/>
      <mass value="0.73"/>
      <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.0025" iyz="0.0001" izz="0.0017"/>
    </inertial>
  </link>
  <joint name="finger_joint1" type="fixed">
    <parent link="hand"/>
    <child link="finger_left"/>
    <origin xyz="0 0.03 0.0584" rpy="0 0 0"/>
  </joint>
  <link name="finger_left">
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="package://demo_arm7_description/meshes/visual/finger_left.dae"/></geometry><material name="black"/></visual>
    <collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="package://demo_arm7_description/meshes/collision/finger_left.stl"/></geometry></collision>
    <inertial>
      <origin xyz="0 0.0145 0.0228" rpy="0 0 0"/>
      <mass value="0.015"/>
      <inertia ixx="2.375e-06" ixy="0" ixz="0" iyy="2.375e-06" iyz="0" izz="7.5e-07"/>
    </inertial>
  </link>
  <joint name="finger_joint2" type="fixed">
    <parent link="hand"/>
    <child link="finger_right"/>
    <origin xyz="0 -0.03 0.0584" rpy="0 0 0"/>
  </joint>
  <link name="finger_right">
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="package://demo_arm7_description/meshes/visual/finger_right.dae"/></geometry><material name="black"/></visual>
    <collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="package://demo_arm7_description/meshes/collision/finger_right.stl"/></geometry></collision>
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
  <gazebo reference="ft_sensor_joint"><provideFeedback>true</provideFeedback><disableFixedJointLumping>true</disableFixedJointLumping></gazebo>
  <gazebo><plugin name="gazebo_ros_control" filename="libgazebo_ros_control.so"><robotNamespace>/demo_arm7</robotNamespace></plugin></gazebo>
</robot>
