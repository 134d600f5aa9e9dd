# One cycle of a follow session (loadopt_ros docs/online.md): published on ~/follow_status every
# cycle and as the Follow action's feedback. Units: m, rad, s; cost in the objective's units.
std_msgs/Header header
uint64 cycle
# "follow" (load descent), "hold" (braking to the last safe command, then repeating it: reason
# says why), "switch" (moving along the self-motion to a proposed configuration), "wait" (no
# command yet),
# "unreachable" (the target is out of reach: the command brakes and holds until a new target)
string mode
bool held
string reason
# objective value at the configuration the cycle started from (NaN while holding)
float64 cost
# the local optimum on the current self-motion branch is reached (the load step is ~0)
bool at_optimum
# the constraint that limited the load step ("" = none): "velocity limit of <joint>",
# "position limit of <joint> (minus zeta1)",
# "self-collision", "obstacles", "singularity margin", "arm angle", "axis tolerance", ...
string active_constraint
# held pose error at the command against the commanded pose (m, rad)
float64 position_error
float64 rotation_error
# largest |joint_states - last command| (rad | m)
float64 tracking_error
# joints whose |tau| exceeds the effort limit (the wrench overloads them; the cycle goes on)
string[] overloaded
# this cycle's compute time (s) and the cycles so far whose compute time exceeded the cycle
float64 compute_time
uint64 overruns
