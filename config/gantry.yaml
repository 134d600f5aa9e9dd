# loadopt_node parameters for the shipped model gantry (Cartesian x-y-z-w, 4 prismatic joints).
#   source env.sh && loadopt_node --ros-args --params-file config/gantry.yaml
#   (in a ROS workspace: ros2 run loadopt_ros loadopt_node --ros-args --params-file ...)
# Parameter names and meanings: docs/architecture.md. Model figures: robots/README.md.
# All joints are prismatic, so the joint loads G + J^T w are the same at every configuration: a
# request answers CONFIGURATION_INDEPENDENT (status 3) and reports the loads.
# Empty arrays are omitted on purpose (ROS 2 cannot type an empty list): node defaults are
# default_joint_weights = all 1, effort_limits = the URDF's (N, one per joint x, y, z, w).
/**/loadopt_node:   # any namespace (-r __ns:=/arm) still gets these
  ros__parameters:
    robot_model: gantry              # shipped name (robots/gantry.urdf) or a URDF path
    base_frame: gantry_base          # floor frame, z up
    tcp_frame: gantry_tcp            # tool tip, z pointing down out of the tool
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
