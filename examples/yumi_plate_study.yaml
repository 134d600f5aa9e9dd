# A study: where on a table plate can the YuMi right arm press 20 N straight down, or push 20 N
# along +x (a part against a fence), without overloading a joint; how hard could it push there;
# and which of four robot placements on the table is best?  docs/studies.md walks through it and its pictures.
#   source env.sh && loadopt study examples/yumi_plate_study.yaml --output yumi_plate.parquet
#   source env.sh && loadopt study plot yumi_plate.parquet --output yumi_plate_img
# 4 placements x 2 objectives x 2 wrenches x 10 x 8 plate points = 1280 tasks (under a minute on
# 2 cores).
# Frames: the study frame is the table's (x forward, y left, z up, m); a placement is the pose
# of the robot's base (yumi_body) in it. Units: m, rad, N, N m.
name: yumi_plate_press
task:                               # the base task (task-file format, docs/solver.md)
  robot: {model: yumi_right, tcp_frame: yumi_tcp_r, base_frame: yumi_body, gravity: true}
  pose:                             # replaced by the sweeps below
    position: [0.3, -0.3, 0.55]
    orientation: [1, 0, 0, 0]
  fixed_axes: [1, 1, 1, 1, 1, 1]
  wrench: [0, 0, -20, 0, 0, 0]
  objective: max
  time_budget: 5.0                  # s; generous, so that no solve stops on time (determinism)
sweep:
  combine: product
  positions:                        # a 0.35 m x 0.42 m plate 0.55 m above the table frame
    plane: {origin: [0.15, -0.52, 0.55], u: [0.35, 0, 0], v: [0, 0.42, 0], nu: 10, nv: 8}
  orientations: [[1, 0, 0, 0]]      # tool z pointing down (x y z w)
  wrenches:
    directions: [[0, 0, -1], [1, 0, 0]]   # the tool presses down / pushes along +x ...
    magnitudes: [20]                # ... with 20 N
  objectives: [max, force]          # max: least worst-joint utilisation at 20 N;
                                    # force: the largest push along -z within every limit
  placements:
    - {name: as_built, xyz: [0, 0, 0], rpy: [0, 0, 0]}
    - {name: back_10cm, xyz: [-0.10, 0, 0], rpy: [0, 0, 0]}
    - {name: left_10cm, xyz: [0, 0.10, 0], rpy: [0, 0, 0]}
    - {name: yaw_-20deg, xyz: [0, 0, 0], rpy: [0, 0, -0.349066]}
