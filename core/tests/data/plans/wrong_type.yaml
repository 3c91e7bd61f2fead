support: double
start: rest
ending: between_feet
vrp_height: high
initial_com: [0.0, 0.0, 0.8]
footsteps:
  - {side: left,  position: [0.0,  0.1, 0.0], yaw: 0.0, duration: 0.6}
  - {side: right, position: [0.0, -0.1, 0.0], yaw: 0.0, duration: 0.6}
