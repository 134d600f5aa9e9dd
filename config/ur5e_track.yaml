# loadopt_node parameters for the shipped model ur5e_track (UR5e on a linear track, 1P + 6R).
#   source env.sh && loadopt_node --ros-args --params-file config/ur5e_track.yaml
#   (in a ROS workspace: ros2 run loadopt_ros loadopt_node --ros-args --params-file ...)
# Parameter names and meanings: docs/architecture.md. Model figures: robots/README.md.
# 7 free joints (track_joint in m, then the six UR joints in rad): redundant for a 6-D pose.
# Empty arrays are omitted on purpose (ROS 2 cannot type an empty list): node defaults are
# default_joint_weights = all 1 (note the mixed units: 1 per N for the track, 1 per N m for the
# arm), effort_limits = the URDF's (1000 N track, 150/150/150/28/28/28 N m UR5e ratings).
/**/loadopt_node:   # any namespace (-r __ns:=/arm) still gets these
  ros__parameters:
    robot_model: ur5e_track          # shipped name (robots/ur5e_track.urdf) or a URDF path
    base_frame: track_base           # track start on the floor, x along the rail, z up
    tcp_frame: tcp                   # 0.10 m along tool0 z
    gravity: true                    # include G(q) in the joint loads
    payload_mass: 0.0                # kg, held at payload_com
    payload_com: [0.0, 0.0, 0.0]     # m, in the TCP frame
    objective: rms                   # rms | max | force
    zeta1: 0.05                      # rad or m
    zeta2: 0.0                       # -
    time_budget: 1.0                 # s per request
    path_time_budget: 30.0           # s per ComputeBestPath goal whose time_budget is 0
    stale_joint_states_s: 0.5        # s: joint_states older than this are not used as the start
    log_enabled: true                # MCAP solve log, one file per run under log_dir (default $ROS_LOG_DIR/loadopt or ~/.ros/log/loadopt)
    service_introspection: "off"     # off | metadata | contents
