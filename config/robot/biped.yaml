# Robot configuration for config/robot/biped.urdf (dcm_walking::core::robot::RobotConfig).
# Nominal stance: slightly bent knees, soles level, ankles under the hips.
left_foot_link: l_foot
right_foot_link: r_foot
nominal_joint_positions:   # [rad]
  l_hip_pitch: -0.3
  l_knee: 0.6
  l_ankle_pitch: -0.3
  r_hip_pitch: -0.3
  r_knee: 0.6
  r_ankle_pitch: -0.3
# sole: omitted -> taken from the box collision of each foot link (0.22 x 0.12 m).
