# A node's answer to the plant's sim-time tick in lockstep mode (see README, "Lockstep").
# The plant advances sim time past a tick only when every lockstep peer has answered it, or
# has said that it has no work before a later time.
std_msgs/Header header              # stamp: the sim time this node has fully processed [s, ns]
string node                         # the answering node's name
builtin_interfaces/Time next_due    # sim time of the node's next scheduled work; zero: every tick
