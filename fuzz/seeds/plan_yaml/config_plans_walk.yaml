# The default demo walk: start at rest on footsteps 0 and 1, continuous double support,
# eight steps of 0.25 m turning left by 0.1 rad per step (0.5 rad in all), then stand between
# the feet. Feet 0.2 m apart, sideways from the walking direction.
support: double
start: rest
ending: between_feet
vrp_height: 0.8
double_support_duration: 0.2
double_support_ratio: 0.5
initial_com: [0.0, 0.0, 0.8]
footsteps:
  - {side: left,  position: [0.0000,  0.1000, 0.0], yaw: 0.0, duration: 0.8}
  - {side: right, position: [0.0000, -0.1000, 0.0], yaw: 0.0, duration: 0.7}
  - {side: left,  position: [0.2500,  0.1000, 0.0], yaw: 0.0, duration: 0.7}
  - {side: right, position: [0.5000, -0.1000, 0.0], yaw: 0.0, duration: 0.7}
  - {side: left,  position: [0.7388,  0.1245, 0.0], yaw: 0.1, duration: 0.7}
  - {side: right, position: [1.0136, -0.0234, 0.0], yaw: 0.2, duration: 0.7}
  - {side: left,  position: [1.2030,  0.2440, 0.0], yaw: 0.3, duration: 0.7}
  - {side: right, position: [1.5018,  0.1538, 0.0], yaw: 0.4, duration: 0.7}
  - {side: left,  position: [1.6343,  0.4535, 0.0], yaw: 0.5, duration: 0.7}
  - {side: right, position: [1.7302,  0.2780, 0.0], yaw: 0.5, duration: 0.8}
