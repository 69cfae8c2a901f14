std_msgs/Header header
builtin_interfaces/Time start
string json
