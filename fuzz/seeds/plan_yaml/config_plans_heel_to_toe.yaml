# Heel-to-toe (section 2.2.3): heel and toe VRP points per foot, DS windows at the heel corners.
# Start at rest, six steps, come to rest between the feet.
support: heel_to_toe
start: rest
ending: between_feet
vrp_height: 0.8
double_support_duration: 0.2
double_support_ratio: 0.5
heel_to_toe_ratio: 0.5
heel_offset: 0.06
toe_offset: 0.08
initial_com: [0.0, 0.0, 0.8]
footsteps:
  - {side: left,  position: [0.0,   0.1, 0.0], yaw: 0.0, duration: 0.8}
  - {side: right, position: [0.0,  -0.1, 0.0], yaw: 0.0, duration: 0.8}
  - {side: left,  position: [0.25,  0.1, 0.0], yaw: 0.0, duration: 0.8}
  - {side: right, position: [0.5,  -0.1, 0.0], yaw: 0.0, duration: 0.8}
  - {side: left,  position: [0.75,  0.1, 0.0], yaw: 0.0, duration: 0.8}
  - {side: right, position: [1.0,  -0.1, 0.0], yaw: 0.0, duration: 0.8}
  - {side: left,  position: [1.25,  0.1, 0.0], yaw: 0.0, duration: 0.8}
  - {side: right, position: [1.25, -0.1, 0.0], yaw: 0.0, duration: 1.0}
