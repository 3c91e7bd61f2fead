# The default demo walk: start at rest, continuous double support, eight steps turning left
# by 0.1 rad per step (0.5 rad in all), then standing between the feet.
support: double
start: rest
ending: between_feet
vrp_height: 0.8
double_support_duration: 0.2
double_support_ratio: 0.5
initial_com: [0.0, 0.0, 0.8]
footsteps:
  - {side: left,  position: [0.0000, 0.1000, 0.000], yaw: 0.000, duration: 0.8}
  - {side: right, position: [0.0000, -0.1000, 0.000], yaw: 0.000, duration: 0.7}
  - {side: left,  position: [0.2000, 0.1000, 0.000], yaw: 0.000, duration: 0.7}
  - {side: right, position: [0.4000, -0.1000, 0.000], yaw: 0.000, duration: 0.7}
  - {side: left,  position: [0.5890, 0.1195, 0.000], yaw: 0.100, duration: 0.7}
  - {side: right, position: [0.8149, -0.0383, 0.000], yaw: 0.200, duration: 0.7}
  - {side: left,  position: [0.9565, 0.2143, 0.000], yaw: 0.300, duration: 0.7}
  - {side: right, position: [1.2092, 0.1046, 0.000], yaw: 0.400, duration: 0.7}
  - {side: left,  position: [1.2979, 0.3803, 0.000], yaw: 0.500, duration: 0.7}
  - {side: right, position: [1.3938, 0.2048, 0.000], yaw: 0.500, duration: 0.8}
