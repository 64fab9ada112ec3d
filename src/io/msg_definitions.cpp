// Definitions of the ROS 2 messages of SPEC §2 and their dependencies. The
// field lists follow the ROS 2 (Humble and later) interface packages field
// for field; comments are left out. sensvla_msgs/LoaderCommand is this
// project's own type (SPEC §2).
#include "io/msg_definitions.h"

#include <map>
#include <set>
#include <sstream>

#include "core/error.h"

namespace sensvla::io {
namespace {

const std::map<std::string, std::string>& definitions() {
  static const std::map<std::string, std::string> defs = {
      {"builtin_interfaces/Time", "int32 sec\nuint32 nanosec\n"},
      {"std_msgs/Header", "builtin_interfaces/Time stamp\nstring frame_id\n"},
      {"std_msgs/String", "string data\n"},
      {"geometry_msgs/Vector3", "float64 x\nfloat64 y\nfloat64 z\n"},
      {"geometry_msgs/Point", "float64 x\nfloat64 y\nfloat64 z\n"},
      {"geometry_msgs/Quaternion", "float64 x 0\nfloat64 y 0\nfloat64 z 0\nfloat64 w 1\n"},
      {"geometry_msgs/Pose", "geometry_msgs/Point position\ngeometry_msgs/Quaternion orientation\n"},
      {"geometry_msgs/PoseWithCovariance", "geometry_msgs/Pose pose\nfloat64[36] covariance\n"},
      {"geometry_msgs/Twist", "geometry_msgs/Vector3 linear\ngeometry_msgs/Vector3 angular\n"},
      {"geometry_msgs/TwistWithCovariance", "geometry_msgs/Twist twist\nfloat64[36] covariance\n"},
      {"geometry_msgs/Transform", "geometry_msgs/Vector3 translation\ngeometry_msgs/Quaternion rotation\n"},
      {"geometry_msgs/TransformStamped",
       "std_msgs/Header header\nstring child_frame_id\ngeometry_msgs/Transform transform\n"},
      {"tf2_msgs/TFMessage", "geometry_msgs/TransformStamped[] transforms\n"},
      {"sensor_msgs/PointField",
       "uint8 INT8=1\nuint8 UINT8=2\nuint8 INT16=3\nuint8 UINT16=4\nuint8 INT32=5\nuint8 UINT32=6\n"
       "uint8 FLOAT32=7\nuint8 FLOAT64=8\n\nstring name\nuint32 offset\nuint8 datatype\nuint32 count\n"},
      {"sensor_msgs/PointCloud2",
       "std_msgs/Header header\nuint32 height\nuint32 width\nsensor_msgs/PointField[] fields\nbool is_bigendian\n"
       "uint32 point_step\nuint32 row_step\nuint8[] data\nbool is_dense\n"},
      {"sensor_msgs/CompressedImage", "std_msgs/Header header\nstring format\nuint8[] data\n"},
      {"sensor_msgs/Image",
       "std_msgs/Header header\nuint32 height\nuint32 width\nstring encoding\nuint8 is_bigendian\nuint32 step\n"
       "uint8[] data\n"},
      {"sensor_msgs/RegionOfInterest",
       "uint32 x_offset\nuint32 y_offset\nuint32 height\nuint32 width\nbool do_rectify\n"},
      {"sensor_msgs/CameraInfo",
       "std_msgs/Header header\nuint32 height\nuint32 width\nstring distortion_model\nfloat64[] d\nfloat64[9] k\n"
       "float64[9] r\nfloat64[12] p\nuint32 binning_x\nuint32 binning_y\nsensor_msgs/RegionOfInterest roi\n"},
      {"sensor_msgs/Imu",
       "std_msgs/Header header\ngeometry_msgs/Quaternion orientation\nfloat64[9] orientation_covariance\n"
       "geometry_msgs/Vector3 angular_velocity\nfloat64[9] angular_velocity_covariance\n"
       "geometry_msgs/Vector3 linear_acceleration\nfloat64[9] linear_acceleration_covariance\n"},
      {"sensor_msgs/JointState",
       "std_msgs/Header header\nstring[] name\nfloat64[] position\nfloat64[] velocity\nfloat64[] effort\n"},
      {"nav_msgs/Odometry",
       "std_msgs/Header header\nstring child_frame_id\ngeometry_msgs/PoseWithCovariance pose\n"
       "geometry_msgs/TwistWithCovariance twist\n"},
      // What the runtime publishes besides its command (SPEC §10): /runtime/status, /policy/path.
      {"diagnostic_msgs/KeyValue", "string key\nstring value\n"},
      {"diagnostic_msgs/DiagnosticStatus",
       "byte OK=0\nbyte WARN=1\nbyte ERROR=2\nbyte STALE=3\n\nbyte level\nstring name\nstring message\n"
       "string hardware_id\ndiagnostic_msgs/KeyValue[] values\n"},
      {"diagnostic_msgs/DiagnosticArray", "std_msgs/Header header\ndiagnostic_msgs/DiagnosticStatus[] status\n"},
      {"geometry_msgs/PoseStamped", "std_msgs/Header header\ngeometry_msgs/Pose pose\n"},
      {"nav_msgs/Path", "std_msgs/Header header\ngeometry_msgs/PoseStamped[] poses\n"},
      {"sensvla_msgs/LoaderCommand",
       "# Wheel-loader command at one 25 Hz control tick (SPEC 2); base_link is the rear body.\n"
       "std_msgs/Header header\n"
       "float64 vx            # commanded longitudinal speed of base_link, m/s (negative = reverse)\n"
       "float64 articulation  # commanded articulation angle, rad (positive: front body turned left)\n"
       "float64 boom_rate     # commanded boom angular rate, rad/s\n"
       "float64 bucket_rate   # commanded bucket angular rate, rad/s\n"},
  };
  return defs;
}

// Types a definition refers to, in field order: every field type with a '/'.
std::vector<std::string> dependencies_of(const std::string& text) {
  std::vector<std::string> deps;
  std::istringstream lines(text);
  std::string line;
  while (std::getline(lines, line)) {
    std::istringstream words(line);
    std::string type;
    if (!(words >> type) || type[0] == '#') continue;
    if (auto bracket = type.find('['); bracket != std::string::npos) type.resize(bracket);
    if (type.find('/') != std::string::npos) deps.push_back(type);
  }
  return deps;
}

void collect(const std::string& type, std::set<std::string>* seen, std::vector<std::string>* order) {
  for (const auto& dep : dependencies_of(msg_definition(type))) {
    if (!seen->insert(dep).second) continue;
    order->push_back(dep);
    collect(dep, seen, order);
  }
}

}  // namespace

std::string short_type_name(const std::string& type) {
  auto pos = type.find("/msg/");
  return pos == std::string::npos ? type : type.substr(0, pos) + "/" + type.substr(pos + 5);
}

std::string full_type_name(const std::string& type) {
  if (type.find("/msg/") != std::string::npos) return type;
  auto slash = type.find('/');
  return slash == std::string::npos ? type : type.substr(0, slash) + "/msg/" + type.substr(slash + 1);
}

const std::string& msg_definition(const std::string& type) {
  auto it = definitions().find(short_type_name(type));
  if (it == definitions().end()) throw_bad_input("no built-in ROS 2 definition for message type '" + type + "'");
  return it->second;
}

std::vector<std::string> known_msg_types() {
  std::vector<std::string> out;
  for (const auto& kv : definitions()) out.push_back(full_type_name(kv.first));
  return out;
}

std::string ros2msg_schema(const std::string& type) {
  std::string text = msg_definition(type);
  std::set<std::string> seen{short_type_name(type)};
  std::vector<std::string> order;
  collect(short_type_name(type), &seen, &order);
  for (const auto& dep : order) {
    text += std::string(80, '=') + "\nMSG: " + dep + "\n" + msg_definition(dep);
  }
  return text;
}

}  // namespace sensvla::io
