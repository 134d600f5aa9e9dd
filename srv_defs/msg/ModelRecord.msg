# Solve log (MCAP, channel <node>/solve_log/model): the robot model the loadopt node solves with.
# Written once per model the node builds (start-up and every accepted parameter change) and
# repeated at the start of every log file that has a solve with this model, so each file stands
# alone. SolveRecord.model_id refers to model_id.

# When the model was built (node clock).
builtin_interfaces/Time stamp

# Identifier of this model within the node run, e.g. "m0", "m1" (SolveRecord.model_id).
string model_id

# Fully qualified name of the node, e.g. "/loadopt_node".
string node_name

# The URDF XML the model was built from.
string urdf

# Every node parameter when the model was built, as a ROS 2 parameter file (YAML text,
# "<node_name>: {ros__parameters: {...}}"), usable with --ros-args --params-file.
string parameters
