# One record of a follow session in the solve log (loadopt_ros docs/online.md "Log and replay"):
# kind "session" (the start: inputs = the options as a task file with the robot inline and the
# model's limits, state = the settings) or "cycle" (every follow_log_every-th cycle: the session state before it and its
# inputs, as loadopt_ros.online.replay writes them; command = what it commanded, rad | m).
builtin_interfaces/Time stamp
string session_id
string kind
uint64 cycle
string model_id
string state
string inputs
float64[] command
bool held
string reason
