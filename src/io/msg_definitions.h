// ROS 2 message definitions (.msg text) of every type sensvla reads or
// writes, and the schema text stored in MCAP Schema records.
//
// rosbag2 stores a `ros2msg` schema as the type's own definition followed by
// each type it depends on, depth first, every one introduced by a line of 80
// '=' and "MSG: package/Type". ros2msg_schema() builds exactly that, so the
// official readers (and Foxglove) can decode our files from the file alone.
// Field types are written fully qualified ("std_msgs/Header"), which both
// the ROS tooling and @foxglove/rosmsg accept.
#pragma once

#include <string>
#include <vector>

namespace sensvla::io {

// "sensor_msgs/msg/Imu" or "sensor_msgs/Imu" -> "sensor_msgs/Imu".
std::string short_type_name(const std::string& type);
// "sensor_msgs/Imu" -> "sensor_msgs/msg/Imu".
std::string full_type_name(const std::string& type);

// The .msg text of one type (without dependencies); throws BadInput for a type
// this project does not know.
const std::string& msg_definition(const std::string& type);
// Every type with a built-in definition, full names ("pkg/msg/Type").
std::vector<std::string> known_msg_types();
// The full concatenated schema text for an MCAP Schema record.
std::string ros2msg_schema(const std::string& type);

}  // namespace sensvla::io
