// CDR encode/decode and JSON views of DiagnosticArray and Path, in the style
// of ros_messages.cpp: one put() and one get() per type listing its fields in
// definition order. The nested Header and Pose codecs of ros_messages.cpp
// are private to that file, so the few lines they take are repeated here.
#include "io/runtime_messages.h"

#include <fastcdr/exceptions/NotEnoughMemoryException.h>

#include "io/cdr.h"

namespace sensvla::io {

using nlohmann::json;

namespace {

using msg::DiagnosticArray, msg::DiagnosticStatus, msg::Header, msg::KeyValue, msg::Path, msg::Pose,
    msg::PoseStamped;

void put(CdrWriter& w, const Header& m) {
  w.write(m.stamp.sec);
  w.write(m.stamp.nanosec);
  w.write(m.frame_id);
}
void get(CdrReader& r, Header& m) {
  r.read(m.stamp.sec, "stamp.sec");
  r.read(m.stamp.nanosec, "stamp.nanosec");
  r.read(m.frame_id, "header.frame_id");
}
void put(CdrWriter& w, const KeyValue& m) {
  w.write(m.key);
  w.write(m.value);
}
void get(CdrReader& r, KeyValue& m) {
  r.read(m.key, "values.key");
  r.read(m.value, "values.value");
}
void put(CdrWriter& w, const DiagnosticStatus& m) {
  w.write(m.level);
  w.write(m.name);
  w.write(m.message);
  w.write(m.hardware_id);
  w.write_sequence_length(m.values.size());
  for (const auto& v : m.values) put(w, v);
}
void get(CdrReader& r, DiagnosticStatus& m) {
  r.read(m.level, "status.level");
  r.read(m.name, "status.name");
  r.read(m.message, "status.message");
  r.read(m.hardware_id, "status.hardware_id");
  // Smallest KeyValue: two empty strings, each a length and its NUL.
  m.values.resize(r.sequence_length("status.values", 5 + 5));
  for (auto& v : m.values) get(r, v);
}
void put(CdrWriter& w, const DiagnosticArray& m) {
  put(w, m.header);
  w.write_sequence_length(m.status.size());
  for (const auto& s : m.status) put(w, s);
}
void get(CdrReader& r, DiagnosticArray& m) {
  get(r, m.header);
  // Smallest DiagnosticStatus: level, three empty strings, an empty sequence.
  m.status.resize(r.sequence_length("status", 1 + 3 * 5 + 4));
  for (auto& s : m.status) get(r, s);
}
void put(CdrWriter& w, const Pose& m) {
  for (double v : {m.position.x, m.position.y, m.position.z, m.orientation.x, m.orientation.y, m.orientation.z,
                   m.orientation.w}) {
    w.write(v);
  }
}
void get(CdrReader& r, Pose& m) {
  r.read(m.position.x, "pose.position");
  r.read(m.position.y, "pose.position");
  r.read(m.position.z, "pose.position");
  r.read(m.orientation.x, "pose.orientation");
  r.read(m.orientation.y, "pose.orientation");
  r.read(m.orientation.z, "pose.orientation");
  r.read(m.orientation.w, "pose.orientation");
}
void put(CdrWriter& w, const Path& m) {
  put(w, m.header);
  w.write_sequence_length(m.poses.size());
  for (const auto& p : m.poses) {
    put(w, p.header);
    put(w, p.pose);
  }
}
void get(CdrReader& r, Path& m) {
  get(r, m.header);
  // Smallest PoseStamped: stamp (8), an empty frame id (5), 7 doubles (56).
  m.poses.resize(r.sequence_length("poses", 8 + 5 + 56));
  for (auto& p : m.poses) {
    get(r, p.header);
    get(r, p.pose);
  }
}

json j(const Header& m) {
  return {{"stamp", {{"sec", m.stamp.sec}, {"nanosec", m.stamp.nanosec}}}, {"frame_id", m.frame_id}};
}
json j(const DiagnosticArray& m) {
  json list = json::array();
  for (const auto& s : m.status) {
    json values = json::array();
    for (const auto& v : s.values) values.push_back({{"key", v.key}, {"value", v.value}});
    list.push_back({{"level", s.level},
                    {"name", s.name},
                    {"message", s.message},
                    {"hardware_id", s.hardware_id},
                    {"values", values}});
  }
  return {{"header", j(m.header)}, {"status", list}};
}
json j(const Pose& m) {
  return {{"position", {{"x", m.position.x}, {"y", m.position.y}, {"z", m.position.z}}},
          {"orientation",
           {{"x", m.orientation.x}, {"y", m.orientation.y}, {"z", m.orientation.z}, {"w", m.orientation.w}}}};
}
json j(const Path& m) {
  json poses = json::array();
  for (const auto& p : m.poses) poses.push_back({{"header", j(p.header)}, {"pose", j(p.pose)}});
  return {{"header", j(m.header)}, {"poses", poses}};
}

size_t capacity_hint(const DiagnosticArray& m) {
  size_t n = 128 + m.header.frame_id.size();
  for (const auto& s : m.status) {
    n += 32 + s.name.size() + s.message.size() + s.hardware_id.size();
    for (const auto& v : s.values) n += 16 + v.key.size() + v.value.size();
  }
  return n;
}
size_t capacity_hint(const Path& m) {
  size_t n = 64 + m.header.frame_id.size();
  for (const auto& p : m.poses) n += 96 + p.header.frame_id.size();
  return n;
}

template <class T>
std::vector<uint8_t> encode_with_retry(const T& message, bool big_endian) {
  size_t capacity = capacity_hint(message);
  for (;;) {
    CdrWriter w(big_endian, capacity);
    try {
      put(w, message);
      return w.take();
    } catch (const eprosima::fastcdr::exception::NotEnoughMemoryException&) {
      capacity *= 2;
    }
  }
}

}  // namespace

#define SENSVLA_RUNTIME_MESSAGE(Type, name)                                 \
  template <>                                                               \
  const char* ros_type_name<Type>() {                                       \
    return name;                                                            \
  }                                                                         \
  template <>                                                               \
  std::vector<uint8_t> encode<Type>(const Type& message, bool big_endian) { \
    return encode_with_retry(message, big_endian);                          \
  }                                                                         \
  template <>                                                               \
  void decode_into<Type>(const uint8_t* data, size_t size, Type* message) { \
    CdrReader r(data, size, name);                                          \
    get(r, *message);                                                       \
  }                                                                         \
  template <>                                                               \
  Type decode<Type>(const uint8_t* data, size_t size) {                     \
    Type message;                                                           \
    decode_into(data, size, &message);                                      \
    return message;                                                         \
  }                                                                         \
  template <>                                                               \
  json to_json<Type>(const Type& message) {                                 \
    return j(message);                                                      \
  }

SENSVLA_RUNTIME_MESSAGE(msg::DiagnosticArray, "diagnostic_msgs/msg/DiagnosticArray")
SENSVLA_RUNTIME_MESSAGE(msg::Path, "nav_msgs/msg/Path")

}  // namespace sensvla::io
