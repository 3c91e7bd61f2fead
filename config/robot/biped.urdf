<?xml version="1.0"?>
<!--
  A lower-body biped written for dcm_walking (not a real robot). Root link: pelvis.
  Two 6-DoF legs: hip yaw (z), hip roll (x), hip pitch (y), knee (y), ankle pitch (y),
  ankle roll (x). Frames: x forward, y left, z up; at zero joint angles the legs are straight.
  Sign convention (axis +y): hip pitch < 0 flexes the hip (thigh forward), knee > 0 bends the
  knee, ankle pitch < 0 brings the toe up. The nominal stance (config/robot/biped.yaml) is hip -0.3, knee 0.6,
  ankle -0.3 rad, which keeps the soles level with the ankles under the hips.
  Masses [kg]: pelvis 6, torso block (upper body, arms, head) 12, per leg 9
  (hip yaw 0.5, hip roll 1.0, thigh 3.5, shank 2.5, ankle 0.4, foot 1.1): 36 in total.
  Inertias are those of the boxes/cylinders sketched in the comments.
  Segment lengths [m]: pelvis to hip yaw 0.08 down, hip yaw to hip roll 0.05 down,
  thigh 0.36, shank 0.36, ankle to sole 0.06. Feet: box collision 0.22 x 0.12 x 0.03,
  centred 0.02 ahead of the ankle, bottom face 0.06 below it.
-->
<robot name="dcm_biped">
  <!-- pelvis: box 0.20 x 0.25 x 0.15 m, 6 kg -->
  <link name="pelvis">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="6.0"/>
      <inertia ixx="0.0425" ixy="0" ixz="0" iyy="0.03125" iyz="0" izz="0.05125"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><box size="0.2 0.25 0.15"/></geometry>
    </visual>
  </link>
  <!-- torso block (upper body): box 0.25 x 0.30 x 0.50 m, 12 kg, its centre 0.38 above the joint -->
  <link name="torso">
    <inertial>
      <origin xyz="0 0 0.38" rpy="0 0 0"/>
      <mass value="12.0"/>
      <inertia ixx="0.34" ixy="0" ixz="0" iyy="0.3125" iyz="0" izz="0.1525"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.38" rpy="0 0 0"/>
      <geometry><box size="0.25 0.3 0.5"/></geometry>
    </visual>
  </link>
  <joint name="torso_fixed" type="fixed">
    <parent link="pelvis"/>
    <child link="torso"/>
    <origin xyz="0 0 0.075" rpy="0 0 0"/>
  </joint>
  <!-- left leg -->
  <!-- hip yaw link: cylinder r 0.04, l 0.05, 0.5 kg -->
  <link name="l_hip_yaw_link">
    <inertial>
      <origin xyz="0 0 -0.025" rpy="0 0 0"/>
      <mass value="0.5"/>
      <inertia ixx="0.000304" ixy="0" ixz="0" iyy="0.000304" iyz="0" izz="0.0004"/>
    </inertial>
  </link>
  <joint name="l_hip_yaw" type="revolute">
    <parent link="pelvis"/>
    <child link="l_hip_yaw_link"/>
    <origin xyz="0 0.09 -0.08" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.8" upper="0.8" effort="80" velocity="6"/>
  </joint>
  <!-- hip roll link: box 0.1 x 0.1 x 0.1, 1.0 kg -->
  <link name="l_hip_roll_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="1.0"/>
      <inertia ixx="0.001667" ixy="0" ixz="0" iyy="0.001667" iyz="0" izz="0.001667"/>
    </inertial>
  </link>
  <joint name="l_hip_roll" type="revolute">
    <parent link="l_hip_yaw_link"/>
    <child link="l_hip_roll_link"/>
    <origin xyz="0 0 -0.05" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.5" upper="0.5" effort="120" velocity="6"/>
  </joint>
  <!-- thigh: cylinder r 0.05, l 0.36, 3.5 kg, centre at mid length -->
  <link name="l_thigh">
    <inertial>
      <origin xyz="0 0 -0.18" rpy="0 0 0"/>
      <mass value="3.5"/>
      <inertia ixx="0.04" ixy="0" ixz="0" iyy="0.04" iyz="0" izz="0.004375"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.18" rpy="0 0 0"/>
      <geometry><box size="0.1 0.1 0.36"/></geometry>
    </visual>
  </link>
  <joint name="l_hip_pitch" type="revolute">
    <parent link="l_hip_roll_link"/>
    <child link="l_thigh"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.8" upper="0.6" effort="150" velocity="6"/>
  </joint>
  <!-- shank: cylinder r 0.04, l 0.36, 2.5 kg, centre at mid length -->
  <link name="l_shank">
    <inertial>
      <origin xyz="0 0 -0.18" rpy="0 0 0"/>
      <mass value="2.5"/>
      <inertia ixx="0.028" ixy="0" ixz="0" iyy="0.028" iyz="0" izz="0.002"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.18" rpy="0 0 0"/>
      <geometry><box size="0.08 0.08 0.36"/></geometry>
    </visual>
  </link>
  <joint name="l_knee" type="revolute">
    <parent link="l_thigh"/>
    <child link="l_shank"/>
    <origin xyz="0 0 -0.36" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="0.0" upper="2.2" effort="150" velocity="6"/>
  </joint>
  <!-- ankle pitch link: box 0.06 x 0.06 x 0.06, 0.4 kg -->
  <link name="l_ankle_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.4"/>
      <inertia ixx="0.00024" ixy="0" ixz="0" iyy="0.00024" iyz="0" izz="0.00024"/>
    </inertial>
  </link>
  <joint name="l_ankle_pitch" type="revolute">
    <parent link="l_shank"/>
    <child link="l_ankle_link"/>
    <origin xyz="0 0 -0.36" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.0" upper="1.0" effort="100" velocity="6"/>
  </joint>
  <!-- foot: box 0.22 x 0.12 x 0.03, 1.1 kg, centre 0.02 ahead of and 0.045 below the ankle -->
  <link name="l_foot">
    <inertial>
      <origin xyz="0.02 0 -0.045" rpy="0 0 0"/>
      <mass value="1.1"/>
      <inertia ixx="0.0014025" ixy="0" ixz="0" iyy="0.004519" iyz="0" izz="0.005757"/>
    </inertial>
    <visual>
      <origin xyz="0.02 0 -0.045" rpy="0 0 0"/>
      <geometry><box size="0.22 0.12 0.03"/></geometry>
    </visual>
    <collision>
      <origin xyz="0.02 0 -0.045" rpy="0 0 0"/>
      <geometry><box size="0.22 0.12 0.03"/></geometry>
    </collision>
  </link>
  <joint name="l_ankle_roll" type="revolute">
    <parent link="l_ankle_link"/>
    <child link="l_foot"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.5" upper="0.5" effort="60" velocity="6"/>
  </joint>
  <!-- sole frame: massless, at the centre of the bottom face of the foot box -->
  <link name="l_sole"/>
  <joint name="l_sole_fixed" type="fixed">
    <parent link="l_foot"/>
    <child link="l_sole"/>
    <origin xyz="0.02 0 -0.06" rpy="0 0 0"/>
  </joint>
  <!-- right leg -->
  <!-- hip yaw link: cylinder r 0.04, l 0.05, 0.5 kg -->
  <link name="r_hip_yaw_link">
    <inertial>
      <origin xyz="0 0 -0.025" rpy="0 0 0"/>
      <mass value="0.5"/>
      <inertia ixx="0.000304" ixy="0" ixz="0" iyy="0.000304" iyz="0" izz="0.0004"/>
    </inertial>
  </link>
  <joint name="r_hip_yaw" type="revolute">
    <parent link="pelvis"/>
    <child link="r_hip_yaw_link"/>
    <origin xyz="0 -0.09 -0.08" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.8" upper="0.8" effort="80" velocity="6"/>
  </joint>
  <!-- hip roll link: box 0.1 x 0.1 x 0.1, 1.0 kg -->
  <link name="r_hip_roll_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="1.0"/>
      <inertia ixx="0.001667" ixy="0" ixz="0" iyy="0.001667" iyz="0" izz="0.001667"/>
    </inertial>
  </link>
  <joint name="r_hip_roll" type="revolute">
    <parent link="r_hip_yaw_link"/>
    <child link="r_hip_roll_link"/>
    <origin xyz="0 0 -0.05" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.5" upper="0.5" effort="120" velocity="6"/>
  </joint>
  <!-- thigh: cylinder r 0.05, l 0.36, 3.5 kg, centre at mid length -->
  <link name="r_thigh">
    <inertial>
      <origin xyz="0 0 -0.18" rpy="0 0 0"/>
      <mass value="3.5"/>
      <inertia ixx="0.04" ixy="0" ixz="0" iyy="0.04" iyz="0" izz="0.004375"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.18" rpy="0 0 0"/>
      <geometry><box size="0.1 0.1 0.36"/></geometry>
    </visual>
  </link>
  <joint name="r_hip_pitch" type="revolute">
    <parent link="r_hip_roll_link"/>
    <child link="r_thigh"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.8" upper="0.6" effort="150" velocity="6"/>
  </joint>
  <!-- shank: cylinder r 0.04, l 0.36, 2.5 kg, centre at mid length -->
  <link name="r_shank">
    <inertial>
      <origin xyz="0 0 -0.18" rpy="0 0 0"/>
      <mass value="2.5"/>
      <inertia ixx="0.028" ixy="0" ixz="0" iyy="0.028" iyz="0" izz="0.002"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.18" rpy="0 0 0"/>
      <geometry><box size="0.08 0.08 0.36"/></geometry>
    </visual>
  </link>
  <joint name="r_knee" type="revolute">
    <parent link="r_thigh"/>
    <child link="r_shank"/>
    <origin xyz="0 0 -0.36" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="0.0" upper="2.2" effort="150" velocity="6"/>
  </joint>
  <!-- ankle pitch link: box 0.06 x 0.06 x 0.06, 0.4 kg -->
  <link name="r_ankle_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.4"/>
      <inertia ixx="0.00024" ixy="0" ixz="0" iyy="0.00024" iyz="0" izz="0.00024"/>
    </inertial>
  </link>
  <joint name="r_ankle_pitch" type="revolute">
    <parent link="r_shank"/>
    <child link="r_ankle_link"/>
    <origin xyz="0 0 -0.36" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.0" upper="1.0" effort="100" velocity="6"/>
  </joint>
  <!-- foot: box 0.22 x 0.12 x 0.03, 1.1 kg, centre 0.02 ahead of and 0.045 below the ankle -->
  <link name="r_foot">
    <inertial>
      <origin xyz="0.02 0 -0.045" rpy="0 0 0"/>
      <mass value="1.1"/>
      <inertia ixx="0.0014025" ixy="0" ixz="0" iyy="0.004519" iyz="0" izz="0.005757"/>
    </inertial>
    <visual>
      <origin xyz="0.02 0 -0.045" rpy="0 0 0"/>
      <geometry><box size="0.22 0.12 0.03"/></geometry>
    </visual>
    <collision>
      <origin xyz="0.02 0 -0.045" rpy="0 0 0"/>
      <geometry><box size="0.22 0.12 0.03"/></geometry>
    </collision>
  </link>
  <joint name="r_ankle_roll" type="revolute">
    <parent link="r_ankle_link"/>
    <child link="r_foot"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.5" upper="0.5" effort="60" velocity="6"/>
  </joint>
  <!-- sole frame: massless, at the centre of the bottom face of the foot box -->
  <link name="r_sole"/>
  <joint name="r_sole_fixed" type="fixed">
    <parent link="r_foot"/>
    <child link="r_sole"/>
    <origin xyz="0.02 0 -0.06" rpy="0 0 0"/>
  </joint>
</robot>
