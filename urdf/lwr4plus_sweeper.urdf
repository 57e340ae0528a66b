<?xml version="1.0"?>
<!-- KUKA LWR 4+ with a flat sweeper blade at the flange.
     Written from the public kinematic and limit values in shared/lwr4plus.md.
     One source of truth: loaded by Pinocchio and compiled by MuJoCo. -->
<robot name="lwr4plus">
  <!-- MuJoCo: keep the fixed flange/tool frames and the visual geometry -->
  <mujoco>
    <compiler fusestatic="false" discardvisual="false" strippath="false"/>
  </mujoco>
  <material name="orange"><color rgba="1.0 0.45 0.05 1"/></material>
  <material name="grey"><color rgba="0.55 0.55 0.58 1"/></material>
  <material name="dark"><color rgba="0.15 0.15 0.17 1"/></material>
  <material name="blade"><color rgba="0.1 0.35 0.85 1"/></material>

  <link name="lwr_base_link">
    <inertial>
      <origin xyz="0 0 0.055" rpy="0 0 0"/>
      <mass value="2"/>
      <inertia ixx="0.00521667" ixy="0" ixz="0" iyy="0.00521667" iyz="0" izz="0.0064"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.055" rpy="0 0 0"/>
      <geometry><cylinder radius="0.08" length="0.11"/></geometry>
      <material name="grey"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.055" rpy="0 0 0"/>
      <geometry><cylinder radius="0.08" length="0.11"/></geometry>
    </collision>
  </link>
  <joint name="a1" type="revolute">
    <parent link="lwr_base_link"/>
    <child link="lwr_link_1"/>
    <origin xyz="0 0 0.11" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.9670597284" upper="2.9670597284" velocity="1.9198621772" effort="176"/>
  </joint>
  <link name="lwr_link_1">
    <inertial>
      <origin xyz="0 0 0.10025" rpy="0 0 0"/>
      <mass value="2.35"/>
      <inertia ixx="0.0107513" ixy="0" ixz="0" iyy="0.0107513" iyz="0" izz="0.0057575"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.10025" rpy="0 0 0"/>
      <geometry><cylinder radius="0.07" length="0.2005"/></geometry>
      <material name="orange"/>
    </visual>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.07"/></geometry>
      <material name="orange"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.10025" rpy="0 0 0"/>
      <geometry><cylinder radius="0.07" length="0.2005"/></geometry>
    </collision>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.07"/></geometry>
    </collision>
  </link>
  <joint name="a2" type="revolute">
    <parent link="lwr_link_1"/>
    <child link="lwr_link_2"/>
    <origin xyz="0 0 0.2005" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-2.0943951024" upper="2.0943951024" velocity="1.9198621772" effort="176"/>
  </joint>
  <link name="lwr_link_2">
    <inertial>
      <origin xyz="0 0 0.1" rpy="0 0 0"/>
      <mass value="2.3"/>
      <inertia ixx="0.0104842" ixy="0" ixz="0" iyy="0.0104842" iyz="0" izz="0.005635"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.1" rpy="0 0 0"/>
      <geometry><cylinder radius="0.07" length="0.2"/></geometry>
      <material name="grey"/>
    </visual>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.07"/></geometry>
      <material name="grey"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.1" rpy="0 0 0"/>
      <geometry><cylinder radius="0.07" length="0.2"/></geometry>
    </collision>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.07"/></geometry>
    </collision>
  </link>
  <joint name="e1" type="revolute">
    <parent link="lwr_link_2"/>
    <child link="lwr_link_3"/>
    <origin xyz="0 0 0.2" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.9670597284" upper="2.9670597284" velocity="2.2340214426" effort="100"/>
  </joint>
  <link name="lwr_link_3">
    <inertial>
      <origin xyz="0 0 0.1" rpy="0 0 0"/>
      <mass value="2.3"/>
      <inertia ixx="0.0104842" ixy="0" ixz="0" iyy="0.0104842" iyz="0" izz="0.005635"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.1" rpy="0 0 0"/>
      <geometry><cylinder radius="0.07" length="0.2"/></geometry>
      <material name="orange"/>
    </visual>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.07"/></geometry>
      <material name="orange"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.1" rpy="0 0 0"/>
      <geometry><cylinder radius="0.07" length="0.2"/></geometry>
    </collision>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.07"/></geometry>
    </collision>
  </link>
  <joint name="a3" type="revolute">
    <parent link="lwr_link_3"/>
    <child link="lwr_link_4"/>
    <origin xyz="0 0 0.2" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.0943951024" upper="2.0943951024" velocity="2.2340214426" effort="100"/>
  </joint>
  <link name="lwr_link_4">
    <inertial>
      <origin xyz="0 0 0.1" rpy="0 0 0"/>
      <mass value="2.3"/>
      <inertia ixx="0.0104842" ixy="0" ixz="0" iyy="0.0104842" iyz="0" izz="0.005635"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.1" rpy="0 0 0"/>
      <geometry><cylinder radius="0.07" length="0.2"/></geometry>
      <material name="grey"/>
    </visual>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.07"/></geometry>
      <material name="grey"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.1" rpy="0 0 0"/>
      <geometry><cylinder radius="0.07" length="0.2"/></geometry>
    </collision>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.07"/></geometry>
    </collision>
  </link>
  <joint name="a4" type="revolute">
    <parent link="lwr_link_4"/>
    <child link="lwr_link_5"/>
    <origin xyz="0 0 0.2" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.9670597284" upper="2.9670597284" velocity="3.5604716741" effort="100"/>
  </joint>
  <link name="lwr_link_5">
    <inertial>
      <origin xyz="0 0 0.095" rpy="0 0 0"/>
      <mass value="2"/>
      <inertia ixx="0.00846667" ixy="0" ixz="0" iyy="0.00846667" iyz="0" izz="0.0049"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.095" rpy="0 0 0"/>
      <geometry><cylinder radius="0.07" length="0.19"/></geometry>
      <material name="orange"/>
    </visual>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.07"/></geometry>
      <material name="orange"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.095" rpy="0 0 0"/>
      <geometry><cylinder radius="0.07" length="0.19"/></geometry>
    </collision>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.07"/></geometry>
    </collision>
  </link>
  <joint name="a5" type="revolute">
    <parent link="lwr_link_5"/>
    <child link="lwr_link_6"/>
    <origin xyz="0 0 0.19" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-2.0943951024" upper="2.0943951024" velocity="3.2114058237" effort="38"/>
  </joint>
  <link name="lwr_link_6">
    <inertial>
      <origin xyz="0 0 0.039" rpy="0 0 0"/>
      <mass value="1.1"/>
      <inertia ixx="0.0019052" ixy="0" ixz="0" iyy="0.0019052" iyz="0" izz="0.002695"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.039" rpy="0 0 0"/>
      <geometry><cylinder radius="0.07" length="0.078"/></geometry>
      <material name="grey"/>
    </visual>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.07"/></geometry>
      <material name="grey"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.039" rpy="0 0 0"/>
      <geometry><cylinder radius="0.07" length="0.078"/></geometry>
    </collision>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.07"/></geometry>
    </collision>
  </link>
  <joint name="a6" type="revolute">
    <parent link="lwr_link_6"/>
    <child link="lwr_link_7"/>
    <origin xyz="0 0 0.078" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.9670597284" upper="2.9670597284" velocity="3.2114058237" effort="38"/>
  </joint>
  <link name="lwr_link_7">
    <inertial>
      <origin xyz="0 0 -0.01" rpy="0 0 0"/>
      <mass value="0.25"/>
      <inertia ixx="0.000108333" ixy="0" ixz="0" iyy="0.000108333" iyz="0" izz="0.0002"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.01" rpy="0 0 0"/>
      <geometry><cylinder radius="0.04" length="0.02"/></geometry>
      <material name="dark"/>
    </visual>
  </link>
  <joint name="flange_joint" type="fixed">
    <parent link="lwr_link_7"/>
    <child link="flange"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>
  <link name="flange">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.001"/>
      <inertia ixx="1e-06" ixy="0" ixz="0" iyy="1e-06" iyz="0" izz="1e-06"/>
    </inertial>
  </link>
  <joint name="sweeper_joint" type="fixed">
    <parent link="flange"/>
    <child link="sweeper"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>
  <link name="sweeper">
    <inertial>
      <origin xyz="0 0 0.1225" rpy="0 0 0"/>
      <mass value="0.4"/>
      <inertia ixx="0.0017926" ixy="0" ixz="0" iyy="0.00126135" iyz="0" izz="0.000552292"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.06" rpy="0 0 0"/>
      <geometry><cylinder radius="0.015" length="0.12"/></geometry>
      <material name="dark"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.06" rpy="0 0 0"/>
      <geometry><cylinder radius="0.015" length="0.12"/></geometry>
    </collision>
    <visual>
      <origin xyz="0 0 0.16" rpy="0 0 0"/>
      <geometry><box size="0.01 0.16 0.08"/></geometry>
      <material name="blade"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.16" rpy="0 0 0"/>
      <geometry><box size="0.01 0.16 0.08"/></geometry>
    </collision>
  </link>
  <!-- tool: bottom centre of the blade; x is the blade face normal (pushing direction),
       y runs along the blade, z points out of the flange -->
  <joint name="tool_joint" type="fixed">
    <parent link="sweeper"/>
    <child link="tool"/>
    <origin xyz="0 0 0.2" rpy="0 0 0"/>
  </joint>
  <link name="tool">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.001"/>
      <inertia ixx="1e-06" ixy="0" ixz="0" iyy="1e-06" iyz="0" izz="1e-06"/>
    </inertial>
  </link>
</robot>
