# A path: the UR5e on its 2 m track sands a 1.5 m long board, pressing 30 N down, from x = 0.25 m
# to x = 1.75 m along the rail (51 waypoints, 3 cm apart). The arm alone reaches ~0.85 m, so the
# track must move. The sanding disc's rotation about its own axis (base z here) is free.
#   source env.sh && loadopt path examples/ur5e_track_path_sanding.yaml
# Format: docs/path.md. Units: m, rad, N, N m, s.
robot:
  model: ur5e_track
orientation: [1, 0, 0, 0]           # x y z w: the tool's z axis along base -z (pointing down)
fixed_axes: [1, 1, 1, 1, 1, 0]      # position and tilt held; rotation about base z free
line:
  from: [0.25, 0.40, 0.20]
  to: [1.75, 0.40, 0.20]
  count: 51
wrench: [0, 0, -30.0, 0, 0, 0]      # the disc presses 30 N down
objective: rms
path_objective: sum
q_start: [0.2, 0.0, -1.57, 1.57, -1.57, -1.57, 0.0]   # track (m), then the six UR joints (rad)
max_joint_step: [0.1, 0.6, 0.6, 0.6, 0.6, 0.6, 0.6]   # per joint between waypoints (m, rad)
time_budget: 60.0
