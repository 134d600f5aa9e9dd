"""The ROS 2 front end: the node (``node``; its serving state ``serving``, its log ``node_log``,
its process ``lifecycle``), its parameters (``params``) and the conversions between ROS messages
and the solver's types (``conversions``). The only modules of the package that import rclpy or
ROS message packages; ``loadopt_node`` is ``node.main``.
"""
