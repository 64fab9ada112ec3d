// The independent DDS peer of the interop tests: Eclipse Cyclone DDS (C,
// Debian cyclonedds-dev 0.10) on a loopback-only configuration of its own
// domain, with the ROS 2 types of ros2_types.idl compiled by idlc, and the
// field-by-field conversions between those C structs and our message
// structs (to_c borrows our strings and buffers; from_c copies).
//
// Cyclone serialises and deserialises with its own code generated from the
// IDL; nothing here touches our codecs, so a payload that matches is a
// payload two implementations agree on.
#pragma once

#include <dds/dds.h>

#include <map>
#include <memory>
#include <string>
#include <vector>

#include "dds/topics.h"
#include "io/ros_messages.h"
#include "io/runtime_messages.h"
#include "ros2_types.h"

namespace sensvla::dds::testing {

// Cyclone on 127.0.0.1 only, no multicast, unicast discovery to the local
// participant ports (the same RTPS port mapping Fast DDS uses).
inline std::string cyclone_loopback_config() {
  return "<CycloneDDS><Domain id=\"any\">"
         "<General><Interfaces><NetworkInterface address=\"127.0.0.1\"/></Interfaces>"
         "<AllowMulticast>false</AllowMulticast></General>"
         "<Discovery><ParticipantIndex>auto</ParticipantIndex><MaxAutoParticipantIndex>20</MaxAutoParticipantIndex>"
         "<Peers><Peer address=\"127.0.0.1\"/></Peers></Discovery>"
         "<Tracing><Verbosity>warning</Verbosity><OutputFile>stderr</OutputFile></Tracing>"
         "</Domain></CycloneDDS>";
}

class CyclonePeer {
 public:
  explicit CyclonePeer(int domain) {
    domain_ = dds_create_domain(static_cast<dds_domainid_t>(domain), cyclone_loopback_config().c_str());
    participant_ = dds_create_participant(static_cast<dds_domainid_t>(domain), nullptr, nullptr);
  }
  ~CyclonePeer() {
    if (participant_ > 0) dds_delete(participant_);
    if (domain_ > 0) dds_delete(domain_);
  }
  bool ok() const { return domain_ > 0 && participant_ > 0; }

  // A writer / reader on the DDS name of `spec.topic` with `spec`'s QoS.
  dds_entity_t writer(const TopicSpec& spec, const dds_topic_descriptor_t* desc) {
    dds_qos_t* q = qos(spec.qos);
    dds_entity_t w = dds_create_writer(participant_, topic(spec, desc), q, nullptr);
    dds_delete_qos(q);
    return w;
  }
  dds_entity_t reader(const TopicSpec& spec, const dds_topic_descriptor_t* desc, int depth = 0) {
    Qos rq = spec.qos;
    if (depth > 0) rq.depth = depth;
    dds_qos_t* q = qos(rq);
    dds_entity_t r = dds_create_reader(participant_, topic(spec, desc), q, nullptr);
    dds_delete_qos(q);
    return r;
  }

  static int matched_readers(dds_entity_t writer) {
    dds_publication_matched_status_t s{};
    return dds_get_publication_matched_status(writer, &s) == DDS_RETCODE_OK ? static_cast<int>(s.current_count) : 0;
  }
  static int matched_writers(dds_entity_t reader) {
    dds_subscription_matched_status_t s{};
    return dds_get_subscription_matched_status(reader, &s) == DDS_RETCODE_OK ? static_cast<int>(s.current_count) : 0;
  }

 private:
  dds_entity_t topic(const TopicSpec& spec, const dds_topic_descriptor_t* desc) {
    const std::string name = dds_topic_name(spec.topic);
    auto it = topics_.find(name);
    if (it != topics_.end()) return it->second;
    return topics_[name] = dds_create_topic(participant_, desc, name.c_str(), nullptr, nullptr);
  }
  static dds_qos_t* qos(const Qos& q) {
    dds_qos_t* out = dds_create_qos();
    dds_qset_reliability(out, q.reliability == Reliability::Reliable ? DDS_RELIABILITY_RELIABLE : DDS_RELIABILITY_BEST_EFFORT,
                         DDS_MSECS(100));
    dds_qset_durability(out, q.durability == Durability::TransientLocal ? DDS_DURABILITY_TRANSIENT_LOCAL
                                                                         : DDS_DURABILITY_VOLATILE);
    dds_qset_history(out, DDS_HISTORY_KEEP_LAST, q.depth);
    return out;
  }

  dds_entity_t domain_ = 0, participant_ = 0;
  std::map<std::string, dds_entity_t> topics_;
};

// ---- conversions -------------------------------------------------------------

// Storage for the C-side arrays a to_c() needs (sequences of structs or strings).
struct Arena {
  std::vector<std::shared_ptr<void>> keep;
  template <class T>
  T* alloc(size_t n) {
    auto v = std::make_shared<std::vector<T>>(n);
    keep.push_back(v);
    return v->data();
  }
};

inline char* c_str(const std::string& s) { return const_cast<char*>(s.c_str()); }

template <class Seq, class T>
void borrow(Seq* seq, const std::vector<T>& v) {
  seq->_maximum = seq->_length = static_cast<uint32_t>(v.size());
  seq->_buffer = const_cast<T*>(v.data());
  seq->_release = false;
}
template <class Seq, class T, class Fn>
void fill(Seq* seq, const std::vector<T>& v, Arena& arena, Fn&& convert) {
  using C = std::remove_pointer_t<decltype(seq->_buffer)>;
  seq->_maximum = seq->_length = static_cast<uint32_t>(v.size());
  seq->_buffer = arena.alloc<C>(v.size());
  seq->_release = false;
  for (size_t i = 0; i < v.size(); ++i) convert(v[i], &seq->_buffer[i]);
}
template <class T, class Seq>
std::vector<T> copy_seq(const Seq& seq) {
  return std::vector<T>(seq._buffer, seq._buffer + seq._length);
}
template <class T, size_t N>
void copy_array(const std::array<T, N>& from, T (&to)[N]) {
  for (size_t i = 0; i < N; ++i) to[i] = from[i];
}
template <class T, size_t N>
std::array<T, N> from_array(const T (&from)[N]) {
  std::array<T, N> out;
  for (size_t i = 0; i < N; ++i) out[i] = from[i];
  return out;
}

namespace m = io::msg;

inline void to_c(const m::Header& h, std_msgs_msg_dds__Header_* c) {
  c->stamp.sec = h.stamp.sec;
  c->stamp.nanosec = h.stamp.nanosec;
  c->frame_id = c_str(h.frame_id);
}
inline m::Header from_c(const std_msgs_msg_dds__Header_& c) { return {{c.stamp.sec, c.stamp.nanosec}, c.frame_id}; }
template <class CV>
void to_c_xyz(const m::Vector3& v, CV* c) {
  c->x = v.x, c->y = v.y, c->z = v.z;
}
template <class CV>
m::Vector3 from_c_xyz(const CV& c) {
  return {c.x, c.y, c.z};
}
inline void to_c(const m::Quaternion& q, geometry_msgs_msg_dds__Quaternion_* c) {
  c->x = q.x, c->y = q.y, c->z = q.z, c->w = q.w;
}
inline m::Quaternion from_c(const geometry_msgs_msg_dds__Quaternion_& c) { return {c.x, c.y, c.z, c.w}; }
inline void to_c(const m::Pose& p, geometry_msgs_msg_dds__Pose_* c) {
  c->position.x = p.position.x, c->position.y = p.position.y, c->position.z = p.position.z;
  to_c(p.orientation, &c->orientation);
}
inline m::Pose from_c(const geometry_msgs_msg_dds__Pose_& c) {
  return {{c.position.x, c.position.y, c.position.z}, from_c(c.orientation)};
}

// One C type per message type, with its descriptor.
template <class M>
struct CType;

#define SENSVLA_CTYPE(M, C)                                                  \
  template <>                                                                \
  struct CType<M> {                                                          \
    using type = C;                                                          \
    static const dds_topic_descriptor_t* desc() { return &C##_desc; }        \
  };
SENSVLA_CTYPE(m::String, std_msgs_msg_dds__String_)
SENSVLA_CTYPE(m::PointCloud2, sensor_msgs_msg_dds__PointCloud2_)
SENSVLA_CTYPE(m::CompressedImage, sensor_msgs_msg_dds__CompressedImage_)
SENSVLA_CTYPE(m::Image, sensor_msgs_msg_dds__Image_)
SENSVLA_CTYPE(m::CameraInfo, sensor_msgs_msg_dds__CameraInfo_)
SENSVLA_CTYPE(m::Imu, sensor_msgs_msg_dds__Imu_)
SENSVLA_CTYPE(m::JointState, sensor_msgs_msg_dds__JointState_)
SENSVLA_CTYPE(m::Odometry, nav_msgs_msg_dds__Odometry_)
SENSVLA_CTYPE(m::LoaderCommand, sensvla_msgs_msg_dds__LoaderCommand_)
SENSVLA_CTYPE(m::TFMessage, tf2_msgs_msg_dds__TFMessage_)
SENSVLA_CTYPE(m::DiagnosticArray, diagnostic_msgs_msg_dds__DiagnosticArray_)
SENSVLA_CTYPE(m::Path, nav_msgs_msg_dds__Path_)
#undef SENSVLA_CTYPE

inline void to_c(const m::String& s, std_msgs_msg_dds__String_* c, Arena&) { c->data = c_str(s.data); }
inline m::String from_c(const std_msgs_msg_dds__String_& c) { return {c.data}; }

inline void to_c(const m::PointCloud2& p, sensor_msgs_msg_dds__PointCloud2_* c, Arena& arena) {
  to_c(p.header, &c->header);
  c->height = p.height, c->width = p.width;
  fill(&c->fields, p.fields, arena, [](const m::PointField& f, sensor_msgs_msg_dds__PointField_* cf) {
    cf->name = c_str(f.name), cf->offset = f.offset, cf->datatype = f.datatype, cf->count = f.count;
  });
  c->is_bigendian = p.is_bigendian, c->point_step = p.point_step, c->row_step = p.row_step;
  borrow(&c->data, p.data);
  c->is_dense = p.is_dense;
}
inline m::PointCloud2 from_c(const sensor_msgs_msg_dds__PointCloud2_& c) {
  m::PointCloud2 p;
  p.header = from_c(c.header);
  p.height = c.height, p.width = c.width;
  for (uint32_t i = 0; i < c.fields._length; ++i) {
    const auto& f = c.fields._buffer[i];
    p.fields.push_back({f.name, f.offset, f.datatype, f.count});
  }
  p.is_bigendian = c.is_bigendian, p.point_step = c.point_step, p.row_step = c.row_step;
  p.data = copy_seq<uint8_t>(c.data);
  p.is_dense = c.is_dense;
  return p;
}

inline void to_c(const m::CompressedImage& i, sensor_msgs_msg_dds__CompressedImage_* c, Arena&) {
  to_c(i.header, &c->header);
  c->format = c_str(i.format);
  borrow(&c->data, i.data);
}
inline m::CompressedImage from_c(const sensor_msgs_msg_dds__CompressedImage_& c) {
  return {from_c(c.header), c.format, copy_seq<uint8_t>(c.data)};
}

inline void to_c(const m::Image& i, sensor_msgs_msg_dds__Image_* c, Arena&) {
  to_c(i.header, &c->header);
  c->height = i.height, c->width = i.width, c->encoding = c_str(i.encoding);
  c->is_bigendian = i.is_bigendian, c->step = i.step;
  borrow(&c->data, i.data);
}
inline m::Image from_c(const sensor_msgs_msg_dds__Image_& c) {
  return {from_c(c.header), c.height, c.width, c.encoding, c.is_bigendian, c.step, copy_seq<uint8_t>(c.data)};
}

inline void to_c(const m::CameraInfo& i, sensor_msgs_msg_dds__CameraInfo_* c, Arena&) {
  to_c(i.header, &c->header);
  c->height = i.height, c->width = i.width, c->distortion_model = c_str(i.distortion_model);
  borrow(&c->d, i.d);
  copy_array(i.k, c->k), copy_array(i.r, c->r), copy_array(i.p, c->p);
  c->binning_x = i.binning_x, c->binning_y = i.binning_y;
  c->roi = {i.roi.x_offset, i.roi.y_offset, i.roi.height, i.roi.width, i.roi.do_rectify};
}
inline m::CameraInfo from_c(const sensor_msgs_msg_dds__CameraInfo_& c) {
  m::CameraInfo i;
  i.header = from_c(c.header);
  i.height = c.height, i.width = c.width, i.distortion_model = c.distortion_model;
  i.d = copy_seq<double>(c.d);
  i.k = from_array(c.k), i.r = from_array(c.r), i.p = from_array(c.p);
  i.binning_x = c.binning_x, i.binning_y = c.binning_y;
  i.roi = {c.roi.x_offset, c.roi.y_offset, c.roi.height, c.roi.width, c.roi.do_rectify};
  return i;
}

inline void to_c(const m::Imu& i, sensor_msgs_msg_dds__Imu_* c, Arena&) {
  to_c(i.header, &c->header);
  to_c(i.orientation, &c->orientation);
  copy_array(i.orientation_covariance, c->orientation_covariance);
  to_c_xyz(i.angular_velocity, &c->angular_velocity);
  copy_array(i.angular_velocity_covariance, c->angular_velocity_covariance);
  to_c_xyz(i.linear_acceleration, &c->linear_acceleration);
  copy_array(i.linear_acceleration_covariance, c->linear_acceleration_covariance);
}
inline m::Imu from_c(const sensor_msgs_msg_dds__Imu_& c) {
  return {from_c(c.header),
          from_c(c.orientation),
          from_array(c.orientation_covariance),
          from_c_xyz(c.angular_velocity),
          from_array(c.angular_velocity_covariance),
          from_c_xyz(c.linear_acceleration),
          from_array(c.linear_acceleration_covariance)};
}

inline void to_c(const m::JointState& j, sensor_msgs_msg_dds__JointState_* c, Arena& arena) {
  to_c(j.header, &c->header);
  fill(&c->name, j.name, arena, [](const std::string& s, char** out) { *out = c_str(s); });
  borrow(&c->position, j.position), borrow(&c->velocity, j.velocity), borrow(&c->effort, j.effort);
}
inline m::JointState from_c(const sensor_msgs_msg_dds__JointState_& c) {
  m::JointState j;
  j.header = from_c(c.header);
  for (uint32_t i = 0; i < c.name._length; ++i) j.name.push_back(c.name._buffer[i]);
  j.position = copy_seq<double>(c.position), j.velocity = copy_seq<double>(c.velocity);
  j.effort = copy_seq<double>(c.effort);
  return j;
}

inline void to_c(const m::Odometry& o, nav_msgs_msg_dds__Odometry_* c, Arena&) {
  to_c(o.header, &c->header);
  c->child_frame_id = c_str(o.child_frame_id);
  to_c(o.pose.pose, &c->pose.pose);
  copy_array(o.pose.covariance, c->pose.covariance);
  to_c_xyz(o.twist.twist.linear, &c->twist.twist.linear);
  to_c_xyz(o.twist.twist.angular, &c->twist.twist.angular);
  copy_array(o.twist.covariance, c->twist.covariance);
}
inline m::Odometry from_c(const nav_msgs_msg_dds__Odometry_& c) {
  m::Odometry o;
  o.header = from_c(c.header);
  o.child_frame_id = c.child_frame_id;
  o.pose.pose = from_c(c.pose.pose);
  o.pose.covariance = from_array(c.pose.covariance);
  o.twist.twist = {from_c_xyz(c.twist.twist.linear), from_c_xyz(c.twist.twist.angular)};
  o.twist.covariance = from_array(c.twist.covariance);
  return o;
}

inline void to_c(const m::LoaderCommand& l, sensvla_msgs_msg_dds__LoaderCommand_* c, Arena&) {
  to_c(l.header, &c->header);
  c->vx = l.vx, c->articulation = l.articulation, c->boom_rate = l.boom_rate, c->bucket_rate = l.bucket_rate;
}
inline m::LoaderCommand from_c(const sensvla_msgs_msg_dds__LoaderCommand_& c) {
  return {from_c(c.header), c.vx, c.articulation, c.boom_rate, c.bucket_rate};
}

inline void to_c(const m::TFMessage& t, tf2_msgs_msg_dds__TFMessage_* c, Arena& arena) {
  fill(&c->transforms, t.transforms, arena, [](const m::TransformStamped& s, geometry_msgs_msg_dds__TransformStamped_* cs) {
    to_c(s.header, &cs->header);
    cs->child_frame_id = c_str(s.child_frame_id);
    to_c_xyz(s.transform.translation, &cs->transform.translation);
    to_c(s.transform.rotation, &cs->transform.rotation);
  });
}
inline m::TFMessage from_c(const tf2_msgs_msg_dds__TFMessage_& c) {
  m::TFMessage t;
  for (uint32_t i = 0; i < c.transforms._length; ++i) {
    const auto& s = c.transforms._buffer[i];
    t.transforms.push_back(
        {from_c(s.header), s.child_frame_id, {from_c_xyz(s.transform.translation), from_c(s.transform.rotation)}});
  }
  return t;
}

inline void to_c(const m::DiagnosticArray& a, diagnostic_msgs_msg_dds__DiagnosticArray_* c, Arena& arena) {
  to_c(a.header, &c->header);
  fill(&c->status, a.status, arena, [&arena](const m::DiagnosticStatus& s, diagnostic_msgs_msg_dds__DiagnosticStatus_* cs) {
    cs->level = s.level, cs->name = c_str(s.name), cs->message = c_str(s.message);
    cs->hardware_id = c_str(s.hardware_id);
    fill(&cs->values, s.values, arena, [](const m::KeyValue& kv, diagnostic_msgs_msg_dds__KeyValue_* ckv) {
      ckv->key = c_str(kv.key), ckv->value = c_str(kv.value);
    });
  });
}
inline m::DiagnosticArray from_c(const diagnostic_msgs_msg_dds__DiagnosticArray_& c) {
  m::DiagnosticArray a;
  a.header = from_c(c.header);
  for (uint32_t i = 0; i < c.status._length; ++i) {
    const auto& s = c.status._buffer[i];
    m::DiagnosticStatus out{s.level, s.name, s.message, s.hardware_id, {}};
    for (uint32_t k = 0; k < s.values._length; ++k) out.values.push_back({s.values._buffer[k].key, s.values._buffer[k].value});
    a.status.push_back(out);
  }
  return a;
}

inline void to_c(const m::Path& p, nav_msgs_msg_dds__Path_* c, Arena& arena) {
  to_c(p.header, &c->header);
  fill(&c->poses, p.poses, arena, [](const m::PoseStamped& s, geometry_msgs_msg_dds__PoseStamped_* cs) {
    to_c(s.header, &cs->header);
    to_c(s.pose, &cs->pose);
  });
}
inline m::Path from_c(const nav_msgs_msg_dds__Path_& c) {
  m::Path p;
  p.header = from_c(c.header);
  for (uint32_t i = 0; i < c.poses._length; ++i) p.poses.push_back({from_c(c.poses._buffer[i].header), from_c(c.poses._buffer[i].pose)});
  return p;
}

}  // namespace sensvla::dds::testing
