# A path: the YuMi right arm presses 10 N down while it moves along a 20 cm edge (41 waypoints,
# 5 mm apart), the tool pointing straight down, the full pose held at every waypoint.
#   source env.sh && loadopt path examples/yumi_path_press_edge.yaml          (a table)
#   source env.sh && loadopt path examples/yumi_path_press_edge.yaml --json   (one JSON object)
# Format: docs/path.md. Units: m, rad, N, N m, s.
robot:
  model: yumi_right                 # a shipped model (robots/), as in task files
orientation: [1, 0, 0, 0]           # x y z w: the tool's z axis along base -z (pointing down)
fixed_axes: [1, 1, 1, 1, 1, 1]      # every waypoint holds its full pose
line:                               # 41 waypoints on the straight edge from -> to
  from: [0.40, -0.10, 0.20]
  to: [0.40, -0.30, 0.20]
  count: 41
wrench: [0, 0, -10.0, 0, 0, 0]      # the tool presses 10 N down at every waypoint
objective: rms
path_objective: sum                 # sum of the waypoints' costs (or max)
q_start: [-0.5882, -1.199, -0.5882, -0.7348, -1.0123, 0.0419, -0.7994]
time_budget: 30.0                   # s for the whole path
