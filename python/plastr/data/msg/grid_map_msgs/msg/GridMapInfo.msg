# The grid map's geometry: grid_map_msgs/msg/GridMapInfo of grid_map_msgs 2.0.0
# (ANYbotics/grid_map, ROS 2), the fields as upstream defines them.
float64 resolution
float64 length_x
float64 length_y
geometry_msgs/Pose pose
