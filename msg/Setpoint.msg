# Everything the controller computed in one tick, in one message (/dcm/setpoint).
# All points and vectors in header.frame_id (the world frame, z up).

uint8 STATE_WAITING_FOR_ESTIMATE=0
uint8 STATE_STANDING=1
uint8 STATE_WALKING=2

uint8 FEEDBACK_CLOSED=0
uint8 FEEDBACK_FAULT=1
uint8 FEEDBACK_RECOVERING=2

uint8 GUARD_PASSED=0
uint8 GUARD_CLAMPED=1
uint8 GUARD_FEED_FORWARD=2
uint8 GUARD_HELD=3

# stamp: time of the tick (node clock); frame_id: the world frame.
std_msgs/Header header

# Controller state (STATE_*).
uint8 state

# The plan being walked (0 while standing before any plan), the footstep index the desired
# state is in (see Footstep order) and the time since the plan started [s].
uint32 plan_id
uint32 footstep_index
float64 plan_time

# Desired CoM position x_d [m] and velocity [m/s].
geometry_msgs/Point com_position
geometry_msgs/Vector3 com_velocity

# Desired DCM xi_d [m] and its velocity [m/s].
geometry_msgs/Point dcm
geometry_msgs/Vector3 dcm_velocity

# Planned VRP r_vrp,d = xi_d - b dxi_d/dt (2.13) [m].
geometry_msgs/Point planned_vrp

# Commanded VRP of the tracking law (2.17a) [m] and its eCMP r_vrp - (0, 0, Delta z_vrp) (2.6) [m].
geometry_msgs/Point commanded_vrp
geometry_msgs/Point ecmp

# Measured DCM xi = x + b dx/dt (2.1) of the CoM state fed to the tracking law [m] and the error
# xi - xi_d [m]: the latest estimate in closed loop (FEEDBACK_CLOSED); in FEEDBACK_FAULT and
# FEEDBACK_RECOVERING the blend of the estimate and the desired state (so dcm_error falls towards
# 0 while the estimate is missing; estimate_age tells how old the estimate is).
geometry_msgs/Point measured_dcm
geometry_msgs/Vector3 dcm_error

# Total contact force setpoint F_contact = (m / b^2)(x - r_ecmp) (2.8) [N], through the CoM.
geometry_msgs/Vector3 contact_force

# Per-foot contact setpoints, summing to the total contact wrench.
FootWrench left
FootWrench right

# Load transfer inside a double-support window: whether one is in progress, which foot is being
# unloaded (Footstep.SIDE_*) and the progress through the window [0, 1].
bool in_transfer
uint8 transfer_from
float64 transfer_progress

# True when the commanded VRP or the force distribution had to be limited (clipped to the
# support polygon or the friction cones) this tick.
bool saturated

# Age of the CoM estimate this tick ran on, tick time - estimate stamp [s], and whether it is
# older than the node's max_estimate_age parameter (the estimator stopped or lags).
float64 estimate_age
bool estimate_stale

# How the tick used the estimate (FEEDBACK_*): CLOSED loop; FAULT: the estimate is stale and
# the DCM feedback fades out (feed-forward on the plan); RECOVERING: it fades back in.
uint8 feedback

# What the output guard did (GUARD_*): PASSED; CLAMPED: the commanded eCMP was moved into the
# support polygon; FEED_FORWARD: the plan's feed-forward setpoint replaced it; HELD: the last
# safe setpoint was repeated.
uint8 guard

# Desired motion of each sole (pose, twist, acceleration, stance or swing and the swing phase),
# world frame: a foot in stance is on its foothold at rest, a swinging foot follows its swing
# trajectory (docs/theory.md §2.6).
FootMotion left_foot
FootMotion right_foot
