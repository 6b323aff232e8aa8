<?xml version="1.0"?>
<!-- The thesis five-bar (Briot 2007, 5.3.1; robots/five_bar.py) as a URDF of the open tree:
     legs A-B-C (q1 absolute, qB relative) and E-D-C (q2, qD); frames C_left and C_right
     (fixed joints) must coincide: give them as [[robot.closures]] in the problem file.
     Joint ranges +-6.3 rad (URDF "continuous" joints would have nq = 2). -->
<robot name="five_bar">
  <link name="world"/>
  <link name="link1">
    <inertial>
      <origin xyz="0.125 0 0" rpy="0 0 0"/>
      <mass value="2.81"/>
      <inertia ixx="2e-08" iyy="0.02" izz="0.02" ixy="0" ixz="0" iyz="0"/>
    </inertial>
  </link>
  <joint name="q1" type="revolute">
    <parent link="world"/>
    <child link="link1"/>
    <origin xyz="-0.2 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.3" upper="6.3" effort="100" velocity="100"/>
  </joint>
  <link name="link2">
    <inertial>
      <origin xyz="0.125 0 0" rpy="0 0 0"/>
      <mass value="1.41"/>
      <inertia ixx="1e-08" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/>
    </inertial>
  </link>
  <joint name="qB" type="revolute">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="0.25 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.3" upper="6.3" effort="100" velocity="100"/>
  </joint>
  <link name="link4">
    <inertial>
      <origin xyz="0.125 0 0" rpy="0 0 0"/>
      <mass value="2.81"/>
      <inertia ixx="2e-08" iyy="0.02" izz="0.02" ixy="0" ixz="0" iyz="0"/>
    </inertial>
  </link>
  <joint name="q2" type="revolute">
    <parent link="world"/>
    <child link="link4"/>
    <origin xyz="0.2 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.3" upper="6.3" effort="100" velocity="100"/>
  </joint>
  <link name="link3">
    <inertial>
      <origin xyz="0.125 0 0" rpy="0 0 0"/>
      <mass value="1.41"/>
      <inertia ixx="1e-08" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/>
    </inertial>
  </link>
  <joint name="qD" type="revolute">
    <parent link="link4"/>
    <child link="link3"/>
    <origin xyz="0.25 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.3" upper="6.3" effort="100" velocity="100"/>
  </joint>
  <link name="C_left"/>
  <joint name="C_left_fixed" type="fixed">
    <parent link="link2"/>
    <child link="C_left"/>
    <origin xyz="0.25 0 0" rpy="0 0 0"/>
  </joint>
  <link name="C_right"/>
  <joint name="C_right_fixed" type="fixed">
    <parent link="link3"/>
    <child link="C_right"/>
    <origin xyz="0.25 0 0" rpy="0 0 0"/>
  </joint>
</robot>
