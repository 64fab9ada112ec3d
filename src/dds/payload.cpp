// Payload checks over our codecs, and the header restamp (payload.h).
#include "dds/payload.h"

#include <cstring>

#include "core/error.h"
#include "io/msg_definitions.h"
#include "io/ros_messages.h"
#include "io/runtime_messages.h"

namespace sensvla::dds {

namespace {

template <class T>
class TypedCheck final : public PayloadCheck {
 public:
  void check(const uint8_t* data, size_t size) override { io::decode_into(data, size, &scratch_); }
  bool full() const override { return true; }

 private:
  T scratch_;
};

class HeaderOnlyCheck final : public PayloadCheck {
 public:
  explicit HeaderOnlyCheck(std::string type) : type_(std::move(type)) {}
  void check(const uint8_t* data, size_t size) override {
    if (size < 4) throw_bad_input("CDR " + type_ + ": message of " + std::to_string(size) + " bytes has no 4-byte CDR header");
    if (data[0] != 0 || data[1] > 1) {
      throw_bad_input("CDR " + type_ + ": expected CDR_BE (00 00) or CDR_LE (00 01), found " + std::to_string(data[0]) +
                      " " + std::to_string(data[1]));
    }
  }
  bool full() const override { return false; }

 private:
  std::string type_;
};

// Every type with a codec, by full ROS name.
#define SENSVLA_DDS_CODEC_TYPES(X)                           \
  X(io::msg::Time, "builtin_interfaces/msg/Time")            \
  X(io::msg::String, "std_msgs/msg/String")                  \
  X(io::msg::Header, "std_msgs/msg/Header")                  \
  X(io::msg::PointCloud2, "sensor_msgs/msg/PointCloud2")     \
  X(io::msg::CompressedImage, "sensor_msgs/msg/CompressedImage") \
  X(io::msg::Image, "sensor_msgs/msg/Image")                 \
  X(io::msg::CameraInfo, "sensor_msgs/msg/CameraInfo")       \
  X(io::msg::Imu, "sensor_msgs/msg/Imu")                     \
  X(io::msg::JointState, "sensor_msgs/msg/JointState")       \
  X(io::msg::Odometry, "nav_msgs/msg/Odometry")              \
  X(io::msg::TransformStamped, "geometry_msgs/msg/TransformStamped") \
  X(io::msg::TFMessage, "tf2_msgs/msg/TFMessage")            \
  X(io::msg::LoaderCommand, "sensvla_msgs/msg/LoaderCommand") \
  X(io::msg::DiagnosticArray, "diagnostic_msgs/msg/DiagnosticArray") \
  X(io::msg::Path, "nav_msgs/msg/Path")

void check_cdr_header(const uint8_t* data, size_t size) {
  if (size < 12) throw_bad_input("header stamp: payload of " + std::to_string(size) + " bytes is shorter than 12");
  if (data[0] != 0 || data[1] > 1) {
    throw_bad_input("header stamp: expected CDR_BE (00 00) or CDR_LE (00 01), found " + std::to_string(data[0]) + " " +
                    std::to_string(data[1]));
  }
}

uint32_t load_u32(const uint8_t* p, bool big_endian) {
  return big_endian ? (uint32_t(p[0]) << 24 | uint32_t(p[1]) << 16 | uint32_t(p[2]) << 8 | p[3])
                    : (uint32_t(p[3]) << 24 | uint32_t(p[2]) << 16 | uint32_t(p[1]) << 8 | p[0]);
}

void store_u32(uint8_t* p, uint32_t v, bool big_endian) {
  for (int i = 0; i < 4; ++i) p[big_endian ? 3 - i : i] = static_cast<uint8_t>(v >> (8 * i));
}

}  // namespace

std::unique_ptr<PayloadCheck> make_payload_check(const std::string& ros_type) {
  const std::string full = io::full_type_name(ros_type);
#define SENSVLA_DDS_MAKE(Type, name) \
  if (full == name) return std::make_unique<TypedCheck<Type>>();
  SENSVLA_DDS_CODEC_TYPES(SENSVLA_DDS_MAKE)
#undef SENSVLA_DDS_MAKE
  return std::make_unique<HeaderOnlyCheck>(full);
}

bool has_codec(const std::string& ros_type) {
  const std::string full = io::full_type_name(ros_type);
#define SENSVLA_DDS_HAS(Type, name) \
  if (full == name) return true;
  SENSVLA_DDS_CODEC_TYPES(SENSVLA_DDS_HAS)
#undef SENSVLA_DDS_HAS
  return false;
}

bool starts_with_header(const std::string& ros_type) {
  const std::string full = io::full_type_name(ros_type);
  if (full == "std_msgs/msg/Header") return true;
  try {
    const std::string& def = io::msg_definition(full);
    // The first field line (constants and comments skipped).
    size_t pos = 0;
    while (pos < def.size()) {
      size_t end = def.find('\n', pos);
      if (end == std::string::npos) end = def.size();
      const std::string line = def.substr(pos, end - pos);
      pos = end + 1;
      if (line.empty() || line[0] == '#' || line.find('=') != std::string::npos) continue;
      return line.rfind("std_msgs/Header ", 0) == 0;
    }
  } catch (const Error&) {
  }
  return false;
}

size_t check_received(PayloadCheck* check, uint8_t* data, size_t size) {
  const bool cdr = size >= 4 && data[0] == 0 && data[1] <= 1;
  if (cdr) {
    const size_t marked = data[3] & 3u;
    if (marked > 0 && size - 4 >= marked) {
      size -= marked;
      data[3] &= static_cast<uint8_t>(~3u);
    } else if (marked == 0 && check != nullptr && check->full() && size % 4 == 0) {
      for (size_t cut = 3; cut >= 1; --cut) {
        if (size - 4 < cut) continue;
        bool zeros = true;
        for (size_t i = size - cut; i < size; ++i) zeros = zeros && data[i] == 0;
        if (!zeros) continue;
        try {
          check->check(data, size - cut);
          return size - cut;
        } catch (const Error&) {
          // the cut bytes belong to the message
        }
      }
    }
  }
  if (check != nullptr) check->check(data, size);
  return size;
}

int64_t header_stamp_ns(const uint8_t* data, size_t size) {
  check_cdr_header(data, size);
  const bool be = data[1] == 0;
  const int32_t sec = static_cast<int32_t>(load_u32(data + 4, be));
  const uint32_t nsec = load_u32(data + 8, be);
  return int64_t{sec} * 1'000'000'000 + nsec;
}

void add_to_header_stamp(uint8_t* data, size_t size, int64_t delta_ns) {
  const int64_t t = header_stamp_ns(data, size) + delta_ns;
  if (t < 0 || t / 1'000'000'000 > INT32_MAX) {
    throw_bad_input("header stamp: " + std::to_string(t) + " ns is outside builtin_interfaces/Time's range");
  }
  const bool be = data[1] == 0;
  store_u32(data + 4, static_cast<uint32_t>(t / 1'000'000'000), be);
  store_u32(data + 8, static_cast<uint32_t>(t % 1'000'000'000), be);
}

}  // namespace sensvla::dds
