# A placement study: where should the UR5e's track be mounted so that every drilling pose of a
# part stays below 60 % of every joint's effort limit?  docs/studies.md ("The UR5e track").
#   source env.sh && loadopt study examples/ur5e_track_study.yaml --output ur5e_track.parquet
#   source env.sh && loadopt study plot ur5e_track.parquet --output ur5e_track_img --limit 0.6
# 12 holes (examples/ur5e_drill_points.csv) x 5 track positions = 60 tasks.
# Study frame: the cell floor (x along the rail, y towards the part, z up, m). A placement is the
# pose of the track's base (track_base) in it: the sweep moves the whole rail in y, from 0.2 m
# closer to 0.4 m further from the part (5 rail positions, 0.15 m apart). The track joint stays
# free, so for every hole the solver also picks the best carriage position.
# Drilling: tool z pointing down, 180 N thrust onto the part.
name: ur5e_track_drilling
task:
  robot: {model: ur5e_track, tcp_frame: tcp, base_frame: track_base, gravity: true}
  pose: {position: [1.0, 0.5, 0.25], orientation: [1, 0, 0, 0]}
  fixed_axes: [1, 1, 1, 1, 1, 1]
  wrench: [0, 0, -180, 0, 0, 0]
  objective: max
  time_budget: 5.0
sweep:
  positions: {file: ur5e_drill_points.csv}       # columns x, y, z (m); others are ignored
  orientations: [[1, 0, 0, 0]]                   # tool z down
  wrenches: {directions: [[0, 0, -1]], magnitudes: [180]}
  placements: {line: {name: rail_y, from: [0, 0.2, 0], to: [0, -0.4, 0], n: 5}}
