# The cell of the shipped ur5e_track (UR5e on a 2 m linear track), for the node parameter
# cell_obstacles_file (docs/collision.md, "From ROS"):
#   source env.sh && loadopt_node --ros-args --params-file config/ur5e_track.yaml \
#     -p cell_obstacles_file:=config/cells/ur5e_track_cell.yaml
# Same form as a task file's obstacles: list (loadopt_ros.collision.Obstacle). Units: m; poses in
# the model's base frame (track_base: on the floor at the track's start, x along the rail, z up)
# unless frame names another link.
obstacles:
  # The floor / table top the track stands on: the solid half-space z <= 0 (n . x <= d with
  # n = (0, 0, 1), d = 0). The rail and the carriage sit on it by design.
  - id: table
    shape: plane
    dimensions: [0.0, 0.0, 1.0, 0.0]
    touch_links: [track_base, track_carriage]
  # A workpiece lying on the table beside the rail: a 0.2 x 0.2 x 0.1 m box, its centre 0.05 m
  # up (bottom face on the table). The tool presses on it by design.
  - id: workpiece
    shape: box
    dimensions: [0.2, 0.2, 0.1]
    pose:
      position: [0.5, -0.3, 0.05]
      orientation: [0.0, 0.0, 0.0, 1.0]
    touch_links: [tool]
