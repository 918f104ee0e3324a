<?xml version="1.0"?>
<!-- A 7-joint arm shaped like a vendor's description, with the joint damping
     such files carry (the last joint: 2 N m s on about 1e-4 kg m^2): written
     for rmuq's tests, not any product. -->
<robot name="demo_arm7">
  <link name="link_base">
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="package://demo_description/meshes/link_base.stl"/></geometry></visual>
    <collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="package://demo_description/meshes/collision/link_base.stl"/></geometry></collision>
    <inertial>
      <origin xyz="0 0 0.09" rpy="0 0 0"/>
      <mass value="2.0"/>
      <inertia ixx="0.0085" ixy="0" ixz="0" iyy="0.0085" iyz="0" izz="0.0057"/>
    </inertial>
  </link>
  <joint name="joint1" type="revolute">
    <parent link="link_base"/>
    <child link="link1"/>
    <origin xyz="0 0 0.267" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.28" upper="6.28" effort="50" velocity="3.14"/>
    <dynamics damping="1.0" friction="0.0"/>
  </joint>
  <link name="link1">
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="package://demo_description/meshes/link1.stl"/></geometry></visual>
    <collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="package://demo_description/meshes/collision/link1.stl"/></geometry></collision>
    <inertial>
      <origin xyz="0 0.02 -0.03" rpy="0 0 0"/>
      <mass value="2.3"/>
      <inertia ixx="0.0057" ixy="0" ixz="0" iyy="0.0054" iyz="0" izz="0.0024"/>
    </inertial>
  </link>
  <joint name="joint2" type="revolute">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="0 0 0" rpy="-1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.0" upper="2.0" effort="50" velocity="3.14"/>
    <dynamics damping="1.0" friction="0.0"/>
  </joint>
  <link name="link2">
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="package://demo_description/meshes/link2.stl"/></geometry></visual>
    <collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="package://demo_description/meshes/collision/link2.stl"/></geometry></collision>
    <inertial>
      <origin xyz="0 -0.12 0.02" rpy="0 0 0"/>
      <mass value="2.1"/>
      <inertia ixx="0.0146" ixy="0" ixz="0" iyy="0.003" iyz="0" izz="0.0144"/>
    </inertial>
  </link>
  <joint name="joint3" type="revolute">
    <parent link="link2"/>
    <child link="link3"/>
    <origin xyz="0 -0.293 0" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.28" upper="6.28" effort="30" velocity="3.14"/>
    <dynamics damping="1.0" friction="0.0"/>
  </joint>
  <link name="link3">
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="package://demo_description/meshes/link3.stl"/></geometry></visual>
    <collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="package://demo_description/meshes/collision/link3.stl"/></geometry></collision>
    <inertial>
      <origin xyz="0.04 0.03 -0.03" rpy="0 0 0"/>
      <mass value="1.3"/>
      <inertia ixx="0.0025" ixy="0" ixz="0" iyy="0.0022" iyz="0" izz="0.0018"/>
    </inertial>
  </link>
  <joint name="joint4" type="revolute">
    <parent link="link3"/>
    <child link="link4"/>
    <origin xyz="0.0525 0 0" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.1" upper="3.1" effort="30" velocity="3.14"/>
    <dynamics damping="1.0" friction="0.0"/>
  </joint>
  <link name="link4">
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="package://demo_description/meshes/link4.stl"/></geometry></visual>
    <collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="package://demo_description/meshes/collision/link4.stl"/></geometry></collision>
    <inertial>
      <origin xyz="0.07 -0.12 0.01" rpy="0 0 0"/>
      <mass value="1.4"/>
      <inertia ixx="0.0056" ixy="0" ixz="0" iyy="0.0021" iyz="0" izz="0.0057"/>
    </inertial>
  </link>
  <joint name="joint5" type="revolute">
    <parent link="link4"/>
    <child link="link5"/>
    <origin xyz="0.0775 -0.3425 0" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.28" upper="6.28" effort="20" velocity="3.14"/>
    <dynamics damping="1.0" friction="0.0"/>
  </joint>
  <link name="link5">
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="package://demo_description/meshes/link5.stl"/></geometry></visual>
    <collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="package://demo_description/meshes/collision/link5.stl"/></geometry></collision>
    <inertial>
      <origin xyz="0 0.03 -0.05" rpy="0 0 0"/>
      <mass value="0.8"/>
      <inertia ixx="0.0018" ixy="0" ixz="0" iyy="0.0016" iyz="0" izz="0.0007"/>
    </inertial>
  </link>
  <joint name="joint6" type="revolute">
    <parent link="link5"/>
    <child link="link6"/>
    <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.1" upper="3.1" effort="20" velocity="3.14"/>
    <dynamics damping="1.0" friction="0.0"/>
  </joint>
  <link name="link6">
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="package://demo_description/meshes/link6.stl"/></geometry></visual>
    <collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="package://demo_description/meshes/collision/link6.stl"/></geometry></collision>
    <inertial>
      <origin xyz="0.07 0.03 0.01" rpy="0 0 0"/>
      <mass value="0.7"/>
      <inertia ixx="0.0008" ixy="0" ixz="0" iyy="0.0011" iyz="0" izz="0.0012"/>
    </inertial>
  </link>
  <joint name="joint7" type="revolute">
    <parent link="link6"/>
    <child link="link7"/>
    <origin xyz="0.076 0.097 0" rpy="-1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.28" upper="6.28" effort="20" velocity="3.14"/>
    <dynamics damping="2.0" friction="0.0"/>
  </joint>
  <link name="link7">
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="package://demo_description/meshes/link7.stl"/></geometry></visual>
    <collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="package://demo_description/meshes/collision/link7.stl"/></geometry></collision>
    <inertial>
      <origin xyz="0 0 -0.01" rpy="0 0 0"/>
      <mass value="0.12"/>
      <inertia ixx="0.0001" ixy="0" ixz="0" iyy="0.0001" iyz="0" izz="0.0001"/>
    </inertial>
  </link>
  <joint name="joint_eef" type="fixed">
    <parent link="link7"/>
    <child link="link_eef"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>
  <link name="link_eef"/>
</robot>
