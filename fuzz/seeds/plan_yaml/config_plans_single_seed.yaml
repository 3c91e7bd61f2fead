# The seed's setting (2.10)-(2.12): single support with point feet, the DCM starting at
# xi_ini,1 of the backwards recursion and coming to rest over the last foothold.
# footsteps[0] is the first support; the last duration is the time standing after arriving.
support: single
start: seed
ending: last_foot
vrp_height: 0.8
initial_com: [0.0, 0.0, 0.8]
footsteps:
  - {side: left,  position: [0.0,  0.1, 0.0], yaw: 0.0, duration: 0.6}
  - {side: right, position: [0.2, -0.1, 0.0], yaw: 0.0, duration: 0.6}
  - {side: left,  position: [0.4,  0.1, 0.0], yaw: 0.0, duration: 0.6}
  - {side: right, position: [0.6, -0.1, 0.0], yaw: 0.0, duration: 0.6}
  - {side: left,  position: [0.8,  0.1, 0.0], yaw: 0.0, duration: 0.6}
  - {side: right, position: [0.8, -0.1, 0.0], yaw: 0.0, duration: 1.0}
