# A better configuration found by the global solver in the background of a follow session
# (~/branch_proposal). Units: rad | m; costs in the objective's units.
std_msgs/Header header
string[] joint_names
float64[] positions
float64 cost
# the cost the cycle held when the proposal came, and the relative gain (cost_now - cost) / |cost_now|
float64 current_cost
float64 gain
# largest joint difference to the held configuration (rad | m)
float64 distance
# true: the session moves there (the goal's allow_switch) along the self-motion
bool switching
