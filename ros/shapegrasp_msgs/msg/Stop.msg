std_msgs/Header header
string reason
string message
uint32 frames
string details
