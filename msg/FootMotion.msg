# Desired motion of one sole, the whole-body controller's foot task (docs/theory.md §2.6). The
# sole centre in the world frame (the enclosing Setpoint's header.frame_id); the sole stays
# horizontal, so the orientation is a rotation about z (the yaw) and the angular velocity and
# acceleration are along z.

uint8 STATE_STANCE=0
uint8 STATE_SWING=1

# STATE_STANCE: on its foothold, at rest (twist and accel zero). STATE_SWING: in the air
# between lift-off and touchdown.
uint8 state

# Progress through the swing, (t - lift-off) / (touchdown - lift-off) [0, 1]; 0 in stance.
float64 swing_phase

# Sole centre [m] and orientation (yaw about world z).
geometry_msgs/Pose pose

# Linear velocity of the sole centre [m/s] and angular velocity (0, 0, yaw rate) [rad/s], world
# axes.
geometry_msgs/Twist twist

# Linear acceleration of the sole centre [m/s^2] and angular acceleration (0, 0, yaw
# acceleration) [rad/s^2], world axes.
geometry_msgs/Accel accel
