# Contact setpoint of one foot: its wrench, where it acts and how the foot touches the ground.

uint8 CONTACT_SWING=0
uint8 CONTACT_FLAT=1
uint8 CONTACT_HEEL=2
uint8 CONTACT_TOE=3

# Contact state of the foot (CONTACT_*).
uint8 contact

# Contact wrench applied by the ground on the foot: force [N] along the world axes, torque [N m]
# about reference_point, world axes. Zero when contact = CONTACT_SWING.
geometry_msgs/Wrench wrench

# Point the torque is taken about: the sole centre of the foot, world frame [m].
geometry_msgs/Point reference_point

# Centre of pressure of this foot's wrench on the sole plane, world frame [m]
# (equal to reference_point when the foot carries no load).
geometry_msgs/Point cop
