support: double
start: rest
ending: between_feet
vrp_height: 0.8
double_support_duration: 0.5
initial_com: [0.0, 0.0, 0.8]
footsteps:
  - {side: left,  position: [0.0,  0.1, 0.0], yaw: 0.0, duration: 0.6}
  - {side: right, position: [0.0, -0.1, 0.0], yaw: 0.0, duration: 0.6}
  - {side: left,  position: [0.2,  0.1, 0.0], yaw: 0.0, duration: 0.4}
  - {side: right, position: [0.4, -0.1, 0.0], yaw: 0.0, duration: 0.6}
