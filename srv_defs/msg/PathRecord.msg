# Solve log (MCAP, channel <node>/solve_log/path): one ComputeBestPath goal and its result.
# The goal and the result themselves are on <action>/goal
# (loadopt_interfaces/action/ComputeBestPath_Goal) and <action>/result
# (loadopt_interfaces/action/ComputeBestPath_Result); the three MCAP messages of one goal carry
# the same MCAP sequence number (= sequence_number). Units: rad | m, s.

# When the goal was accepted (node clock).
builtin_interfaces/Time stamp

# Number of the goal within the node run (shared with the solves' sequence numbers).
int64 sequence_number

# The action goal id (unique_identifier_msgs/UUID bytes).
uint8[16] goal_id

# ModelRecord.model_id of the model that solved it.
string model_id

# The start configuration (free joints, model order), empty when there was none.
sensor_msgs/JointState start

# Where the start came from: "goal.initial", "joint_states (age 0.02 s at acceptance)", "none".
string start_source

# The resolved path task in the path-file format of loadopt_ros.path.pathfile (JSON text; the
# robot without its URDF, which the ModelRecord holds): poses in the base frame, the start, the
# weights, max_joint_step, the geometry and the time budget. Empty when the goal was rejected
# before a task existed.
string path

# Outcome (STATUS_* of ComputeBestPath_Result), the path objective, waypoints covered.
uint8 status
bool success
float64 path_cost
uint32 n_waypoints
uint32 waypoints_covered
# Solver time and the time budget it had (s).
float64 solve_time
float64 time_budget
# Every statistic the node passed (JSON mapping text): wall time, feedback messages, cancel.
string stats
