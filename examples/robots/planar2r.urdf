<?xml version="1.0"?>
<!--
  The built-in arm2r mechanism (docs/model.md section 7) written as URDF: a
  planar two-link arm in the horizontal x-y plane, joint axes along z, so
  that gravity (along -z by default) acts along the joint axes and produces
  no joint torque. Nominal values of the built-in arm: link lengths
  L = 0.5 m, masses m = 1 kg, centres of mass a = 0.25 m from each link's
  joint, inertia about the centre of mass I_zz = m L^2 / 12 (slender rod,
  the built-in arm's assumption).

  Assumption (ours): a rod has no inertia about its own axis, but a rigid
  body's inertia must be positive definite, so each link is given a small
  I_xx = 1e-4 kg m^2 about its long axis (it does not enter the planar
  dynamics). The tool frame at the end of link 2 is massless.
-->
<robot name="planar2r">
  <link name="base"/>
  <joint name="shoulder" type="continuous">
    <parent link="base"/>
    <child link="link1"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
  </joint>
  <link name="link1">
    <inertial>
      <origin xyz="0.25 0 0" rpy="0 0 0"/>
      <mass value="1"/>
      <inertia ixx="1e-4" ixy="0" ixz="0" iyy="0.020833333333333332" iyz="0" izz="0.020833333333333332"/>
    </inertial>
  </link>
  <joint name="elbow" type="continuous">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="0.5 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
  </joint>
  <link name="link2">
    <inertial>
      <origin xyz="0.25 0 0" rpy="0 0 0"/>
      <mass value="1"/>
      <inertia ixx="1e-4" ixy="0" ixz="0" iyy="0.020833333333333332" iyz="0" izz="0.020833333333333332"/>
    </inertial>
  </link>
  <joint name="tool_mount" type="fixed">
    <parent link="link2"/>
    <child link="tool"/>
    <origin xyz="0.5 0 0" rpy="0 0 0"/>
  </joint>
  <link name="tool"/>
</robot>
