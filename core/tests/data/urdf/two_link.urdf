<?xml version="1.0"?>
<!-- Hand FK example. base (2 kg at its origin) -> revolute j1 -> arm (1 kg, 0.4 m along its z)
     -> prismatic j2 -> tip (1 kg at its origin).
     j1: origin xyz (0.1, 0, 0.5), rpy (0, 0, π/2), axis x.  Arm frame = Trans · Rz(π/2) · Rx(q1):
         its x axis is world y, its z axis is (sin q1, 0, cos q1).
     j2: origin 0.8 m along the arm's z, slides along the arm's z by d2.
     At q1 = π/2, d2 = 0.2: arm CoM (0.5, 0, 0.5), tip (1.1, 0, 0.5), total CoM (0.4, 0, 0.25). -->
<robot name="two_link">
  <link name="base">
    <inertial>
      <mass value="2"/>
      <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/>
    </inertial>
  </link>
  <link name="arm">
    <inertial>
      <origin xyz="0 0 0.4" rpy="0 0 0"/>
      <mass value="1"/>
      <inertia ixx="0.05" ixy="0" ixz="0" iyy="0.05" iyz="0" izz="0.001"/>
    </inertial>
  </link>
  <link name="tip">
    <inertial>
      <mass value="1"/>
      <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.001"/>
    </inertial>
  </link>
  <joint name="j1" type="continuous">
    <parent link="base"/>
    <child link="arm"/>
    <origin xyz="0.1 0 0.5" rpy="0 0 1.5707963267948966"/>
    <axis xyz="2 0 0"/>
  </joint>
  <joint name="j2" type="prismatic">
    <parent link="arm"/>
    <child link="tip"/>
    <origin xyz="0 0 0.8" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="0" upper="0.3" effort="10" velocity="1"/>
  </joint>
</robot>
