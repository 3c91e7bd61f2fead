# A footstep plan, accepted or rejected as a whole (the answer goes to /dcm/plan_status).
# Mirrors the plan files in config/plans/*.yaml field by field; validated exactly like them,
# once, by the controller with its limits (a defect reads the same from a file and a message).

uint8 SUPPORT_SINGLE=0
uint8 SUPPORT_DOUBLE=1
uint8 SUPPORT_HEEL_TO_TOE=2

uint8 START_REST=0
uint8 START_SEED=1

uint8 ENDING_BETWEEN_FEET=0
uint8 ENDING_LAST_FOOT=1

# What `footsteps` lists (see `stance` below and docs/plans.md, "Plans from footstep sources").
uint8 STANCE_INCLUDED=0
uint8 STANCE_CURRENT=1

# frame_id: the world frame every position below is expressed in (must equal the node's
# world_frame parameter); stamp: when the plan was made.
std_msgs/Header header

# Identifier chosen by the sender, echoed in every PlanStatus about this plan.
uint32 plan_id

# Support mode (SUPPORT_*), start mode (START_*) and ending mode (ENDING_*).
uint8 support
uint8 start
uint8 ending

# STANCE_INCLUDED (plan files, the `plan` tool): footsteps[0] and footsteps[1] are where the two
# feet stand now (checked, to stance_position_tolerance); accepted only while the robot stands.
# STANCE_CURRENT (footstep planners, teleoperation): footsteps are only the steps to take. While
# standing, the node prepends where the feet stand (the foot that steps first as footsteps[0]);
# while walking, the plan replaces every step not yet begun (the step in progress is kept, the
# desired DCM stays continuous) and must keep the walk's support mode and timing fields. An
# empty STANCE_CURRENT plan during a walk is a stop: the walk ends at the next feasible stance.
# A plan with the plan_id of the walk is an update of it, handled the same way.
uint8 stance

# Height of the VRP above its eCMP, Delta z_vrp = b^2 g [m] (sets b and omega, spec Conventions).
float64 vrp_height
# Double-support window length around every DCM corner point [s] (support = double).
float64 double_support_duration
# Fraction of a double-support window spent before the corner point [-], in [0, 1].
float64 double_support_ratio
# Fraction of a step spent on the heel VRP (support = heel_to_toe) [-], in [0, 1].
float64 heel_to_toe_ratio
# Distance from the sole centre back to the heel VRP, along the foot [m].
float64 heel_offset
# Distance from the sole centre forward to the toe VRP, along the foot [m].
float64 toe_offset

# Initial CoM position in header.frame_id [m] (used by start = START_REST).
geometry_msgs/Point initial_com

# The footholds in order (with STANCE_INCLUDED the first two are the initial stance).
Footstep[] footsteps
