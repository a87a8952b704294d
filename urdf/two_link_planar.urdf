<?xml version="1.0"?>
<!-- Reference two-link planar arm standing in for Table 1 of the NRFTC paper.
     Every value and its source: urdf/README.md.
     The arm moves in the x-y plane (joint axes along z); experiments use
     gravity (0, -9.81, 0), so the plane is vertical. -->
<robot name="two_link_planar">
  <material name="base_grey"><color rgba="0.35 0.35 0.38 1"/></material>
  <material name="link_blue"><color rgba="0.20 0.45 0.80 1"/></material>
  <material name="link_orange"><color rgba="0.90 0.50 0.15 1"/></material>
  <material name="joint_black"><color rgba="0.10 0.10 0.10 1"/></material>

  <link name="base_link">
    <visual>
      <origin xyz="0 0 -0.03" rpy="0 0 0"/>
      <geometry><box size="0.12 0.12 0.04"/></geometry>
      <material name="base_grey"/>
    </visual>
  </link>

  <joint name="joint1" type="revolute">
    <parent link="base_link"/>
    <child link="link1"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.14159265" upper="3.14159265" effort="1000" velocity="20"/>
  </joint>

  <link name="link1">
    <!-- uniform rod: l1 = 0.5 m, m1 = 10 kg, COM at mid-length,
         Izz = Iyy = m l^2 / 12 = 0.208333..., Ixx = m r^2 / 2 with r = 0.02 m -->
    <inertial>
      <origin xyz="0.25 0 0" rpy="0 0 0"/>
      <mass value="10.0"/>
      <inertia ixx="0.002" ixy="0" ixz="0" iyy="0.20833333333333334" iyz="0" izz="0.20833333333333334"/>
    </inertial>
    <visual>
      <origin xyz="0.25 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.02" length="0.5"/></geometry>
      <material name="link_blue"/>
    </visual>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.035"/></geometry>
      <material name="joint_black"/>
    </visual>
  </link>

  <joint name="joint2" type="revolute">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="0.5 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.14159265" upper="3.14159265" effort="1000" velocity="20"/>
  </joint>

  <link name="link2">
    <!-- uniform rod: l2 = 0.5 m, m2 = 10 kg, same inertia as link1 -->
    <inertial>
      <origin xyz="0.25 0 0" rpy="0 0 0"/>
      <mass value="10.0"/>
      <inertia ixx="0.002" ixy="0" ixz="0" iyy="0.20833333333333334" iyz="0" izz="0.20833333333333334"/>
    </inertial>
    <visual>
      <origin xyz="0.25 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.02" length="0.5"/></geometry>
      <material name="link_orange"/>
    </visual>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.03"/></geometry>
      <material name="joint_black"/>
    </visual>
  </link>

  <joint name="ee_joint" type="fixed">
    <parent link="link2"/>
    <child link="ee"/>
    <origin xyz="0.5 0 0" rpy="0 0 0"/>
  </joint>

  <link name="ee">
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.025"/></geometry>
      <material name="joint_black"/>
    </visual>
  </link>
</robot>
