# Solve log (MCAP, channel <node>/solve_log/solve): one answered ComputeBestConfiguration call.
# The request and the response of the same call are on the service-event channel
# (<service>/_service_event, loadopt_interfaces/srv/ComputeBestConfiguration_Event) with the
# same sequence_number. Units: rad | m, s.

# When the request was received (node clock).
builtin_interfaces/Time stamp

# Number of the call within the node run (= info.sequence_number of its service events).
int64 sequence_number

# ModelRecord.model_id of the model that solved it.
string model_id

# The start configuration handed to the solver: model joint names (free joints) and positions.
# Empty (no names) when the solver started from its own IK seeds.
sensor_msgs/JointState start

# Where the start came from: "request.initial", "joint_states (age 0.02 s)", "ik seeds".
string start_source

# The resolved task in the task-file format of loadopt_ros.taskfile (YAML text), so that it can be
# solved again offline (loadopt export / loadopt replay). Empty when the request was rejected
# before a task existed.
string task

# Solve statistics. status uses the STATUS_* codes of ComputeBestConfiguration.srv.
uint8 status
bool success
float64 cost
# Objective evaluations the search made (the reproducible measure of its work).
uint32 evaluations
# Solver time (s) and the time budget it had (s).
float64 solve_time
float64 time_budget
# Every statistic the node passed, including the ones above (YAML mapping text).
string stats
