# Continuous double support (2.13)-(2.15): start at rest on the first two footholds, walk five
# steps (one up a 5 cm step), and come to rest between the feet.
support: double
start: rest
ending: between_feet
vrp_height: 0.8
double_support_duration: 0.2
double_support_ratio: 0.5
initial_com: [0.0, 0.0, 0.8]
footsteps:
  - {side: left,  position: [0.0,  0.1, 0.0],  yaw: 0.0, duration: 0.8}
  - {side: right, position: [0.0, -0.1, 0.0],  yaw: 0.0, duration: 0.7}
  - {side: left,  position: [0.2,  0.1, 0.0],  yaw: 0.0, duration: 0.7}
  - {side: right, position: [0.4, -0.1, 0.05], yaw: 0.0, duration: 0.7}
  - {side: left,  position: [0.6,  0.1, 0.05], yaw: 0.0, duration: 0.7}
  - {side: right, position: [0.8, -0.1, 0.05], yaw: 0.0, duration: 0.7}
  - {side: left,  position: [0.8,  0.1, 0.05], yaw: 0.0, duration: 1.0}
