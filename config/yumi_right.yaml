# loadopt_node parameters for the shipped model yumi_right (ABB YuMi IRB 14000, right arm).
#   source env.sh && loadopt_node --ros-args --params-file config/yumi_right.yaml
#   (in a ROS workspace: ros2 run loadopt_ros loadopt_node --ros-args --params-file ...)
# Parameter names and meanings: docs/architecture.md. Model figures: robots/README.md.
# Empty arrays are omitted on purpose (ROS 2 cannot type an empty list): the node's defaults are
# default_joint_weights = all 1, effort_limits = the URDF's (estimates for YuMi: override them with
# effort_limits, N m, one per free joint in chain order, if you know better figures).
/**/loadopt_node:   # any namespace (-r __ns:=/arm) still gets these
  ros__parameters:
    robot_model: yumi_right          # shipped name (robots/yumi_right.urdf) or a URDF path
    base_frame: yumi_body            # every task vector is in this frame's axes
    tcp_frame: yumi_tcp_r            # 0.136 m along link_7 z, between the finger tips
    # locked_joints: none (the gripper is fixed in this model)
    gravity: true                    # include G(q) in the joint loads
    payload_mass: 0.0                # kg, held at payload_com (rated payload 0.5 kg)
    payload_com: [0.0, 0.0, 0.0]     # m, in the TCP frame
    objective: rms                   # rms | max | force
    zeta1: 0.05                      # rad or m
    zeta2: 0.0                       # -
    time_budget: 1.0                 # s per request
    path_time_budget: 30.0           # s per ComputeBestPath goal whose time_budget is 0
    stale_joint_states_s: 0.5        # s: joint_states older than this are not used as the start
    log_enabled: true                # MCAP solve log, one file per run under log_dir (default $ROS_LOG_DIR/loadopt or ~/.ros/log/loadopt)
    service_introspection: "off"     # off | metadata | contents
