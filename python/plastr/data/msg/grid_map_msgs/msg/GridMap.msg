# A multi-layered grid map: grid_map_msgs/msg/GridMap of grid_map_msgs 2.0.0
# (ANYbotics/grid_map, ROS 2), the fields as upstream defines them.
std_msgs/Header header
GridMapInfo info
string[] layers
string[] basic_layers
std_msgs/Float32MultiArray[] data
uint16 outer_start_index
uint16 inner_start_index
