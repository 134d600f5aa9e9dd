# loadopt_node parameters for the shipped model yumi (ABB YuMi IRB 14000, both arms, 14 joints).
#   source env.sh && loadopt_node --ros-args --params-file config/yumi.yaml
#   (in a ROS workspace: ros2 run loadopt_ros loadopt_node --ros-args --params-file ...)
# Parameter names and meanings: docs/architecture.md. Model figures: robots/README.md.
# A request moves one arm: the left arm is locked here in ABB's tucked "sync" pose, the right arm
# (7 free joints, chain order) works at yumi_tcp_r. To use the left arm instead, lock the _r joints
# and set tcp_frame: yumi_tcp_l.
# Empty arrays are omitted on purpose (ROS 2 cannot type an empty list): node defaults are
# default_joint_weights = all 1, effort_limits = the URDF's (estimates: override with effort_limits,
# N m, one per free joint in model order).
/**/loadopt_node:   # any namespace (-r __ns:=/arm) still gets these
  ros__parameters:
    robot_model: yumi                # shipped name (robots/yumi.urdf) or a URDF path
    base_frame: yumi_body            # every task vector is in this frame's axes
    tcp_frame: yumi_tcp_r            # right-arm TCP, 0.136 m along link_7_r z
    locked_joints:
      # left arm, chain order (ABB axes 1, 2, 7, 3, 4, 5, 6): 0, -130, 135, 30, 0, 40, 0 deg
      names: [yumi_joint_1_l, yumi_joint_2_l, yumi_joint_7_l, yumi_joint_3_l, yumi_joint_4_l, yumi_joint_5_l, yumi_joint_6_l]
      positions: [0.0, -2.268928, 2.356194, 0.523599, 0.0, 0.698132, 0.0]   # rad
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
