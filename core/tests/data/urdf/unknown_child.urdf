<?xml version="1.0"?>
<!-- mini.urdf except: joint r_hip names child "r_sole". -->
<robot name="mini">
  <link name="base">
    <inertial>
      <origin xyz="0 0 0"/>
      <mass value="5"/>
      <inertia ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1"/>
    </inertial>
  </link>
  <link name="l_foot">
    <inertial>
      <origin xyz="0 0 -0.01"/>
      <mass value="1"/>
      <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.001"/>
    </inertial>
    <collision>
      <origin xyz="0 0 -0.01"/>
      <geometry><box size="0.2 0.1 0.02"/></geometry>
    </collision>
  </link>
  <link name="r_foot">
    <inertial>
      <origin xyz="0 0 -0.01"/>
      <mass value="1"/>
      <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.001"/>
    </inertial>
    <collision>
      <origin xyz="0 0 -0.01"/>
      <geometry><box size="0.2 0.1 0.02"/></geometry>
    </collision>
  </link>
  <joint name="l_hip" type="revolute">
    <parent link="base"/>
    <child link="l_foot"/>
    <origin xyz="0 0.1 -0.8"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1" upper="1" effort="10" velocity="1"/>
  </joint>
  <joint name="r_hip" type="revolute">
    <parent link="base"/>
    <child link="r_sole"/>
    <origin xyz="0 -0.1 -0.8"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1" upper="1" effort="10" velocity="1"/>
  </joint>
</robot>
