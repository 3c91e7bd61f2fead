# Up three 0.1 m stairs, one foot after the other onto each stair (step-to), continuous double
# support. Each stair's tread is 0.25 m deep and centred on its footholds, so the edge a swing
# crosses lies halfway between the two footholds of the swing; the apex (swing_height above the
# higher foothold, at mid-swing) is right above it. The last swing asks for a higher apex.
support: double
start: rest
ending: between_feet
vrp_height: 0.8
double_support_duration: 0.2
double_support_ratio: 0.5
initial_com: [0.0, 0.0, 0.8]
footsteps:
  - {side: left,  position: [0.0,  0.1, 0.0], yaw: 0.0, duration: 0.8}
  - {side: right, position: [0.0, -0.1, 0.0], yaw: 0.0, duration: 0.8}
  - {side: left,  position: [0.25,  0.1, 0.1], yaw: 0.0, duration: 0.8}
  - {side: right, position: [0.25, -0.1, 0.1], yaw: 0.0, duration: 0.8}
  - {side: left,  position: [0.5,  0.1, 0.2], yaw: 0.0, duration: 0.8}
  - {side: right, position: [0.5, -0.1, 0.2], yaw: 0.0, duration: 0.8}
  - {side: left,  position: [0.75,  0.1, 0.3], yaw: 0.0, duration: 0.8}
  - {side: right, position: [0.75, -0.1, 0.3], yaw: 0.0, duration: 1.0, swing_height: 0.08}
