// Fault injection (see fault_injector.h).
#include "closed_loop/fault_injector.h"

#include <cmath>
#include <cstring>
#include <limits>

#include "closed_loop/stream_messages.h"
#include "core/error.h"
#include "io/image_codec.h"
#include "io/ros_messages.h"

namespace sensvla::loop {

using runtime::FaultKind;

std::vector<uint8_t> with_stamp(const std::vector<uint8_t>& cdr, int64_t stamp_ns) {
  if (cdr.size() < 12) throw_bad_input("CDR payload of " + std::to_string(cdr.size()) + " bytes: no header stamp");
  std::vector<uint8_t> out = cdr;
  const int32_t sec = static_cast<int32_t>(stamp_ns / 1'000'000'000);
  const uint32_t nsec = static_cast<uint32_t>(stamp_ns % 1'000'000'000);
  const bool little = cdr[1] & 1;  // encapsulation CDR_LE = 0x0001, CDR_BE = 0x0000
  uint8_t b[8];
  for (int i = 0; i < 4; ++i) {
    const int shift = little ? 8 * i : 8 * (3 - i);
    b[i] = static_cast<uint8_t>(static_cast<uint32_t>(sec) >> shift);
    b[4 + i] = static_cast<uint8_t>(nsec >> shift);
  }
  std::memcpy(out.data() + 4, b, 8);
  return out;
}

FaultInjector::FaultInjector(runtime::FaultPlan plan, int64_t episode_start_ns)
    : plan_(std::move(plan)), start_ns_(episode_start_ns) {}

void FaultInjector::push(WireMessage m) {
  const auto stream = stream_of_topic(m.topic);
  if (stream && !plan_.empty()) {
    const runtime::ActiveFaults f = plan_.active(*stream, m.stamp_ns - start_ns_);
    if (!f.any()) {
      last_healthy_[m.topic] = m.data;
    } else {
      if (f.has(FaultKind::Drop)) {
        ++counters_.dropped;
        return;
      }
      m.data = apply(*stream, f, m);
      if (!m.data) {
        ++counters_.dropped;
        return;
      }
      if (f.has(FaultKind::Delay)) m.arrival_ns += f.delay_ns, ++counters_.delayed;
    }
  }
  queue_.emplace(std::make_tuple(m.arrival_ns, order_++), std::move(m));
}

Payload FaultInjector::apply(runtime::StreamId stream, const runtime::ActiveFaults& f, const WireMessage& m) {
  Payload data = m.data;
  if (f.has(FaultKind::Freeze)) {
    auto it = last_healthy_.find(m.topic);
    if (it == last_healthy_.end()) return nullptr;
    data = std::make_shared<const std::vector<uint8_t>>(with_stamp(*it->second, m.stamp_ns));
    ++counters_.frozen;
    return data;  // the frozen buffer is what the driver repeats; nothing else applies to it
  }
  const runtime::StreamKind kind = runtime::stream_kind(stream);
  if (f.has(FaultKind::Black) && kind == runtime::StreamKind::Camera) return ++counters_.blackened, black_frame(m);
  if (f.has(FaultKind::Sparse) && kind == runtime::StreamKind::Lidar) return ++counters_.sparsified, sparse_sweep(m);
  if (f.has(FaultKind::Nan) && kind != runtime::StreamKind::Camera && kind != runtime::StreamKind::Lidar)
    return ++counters_.poisoned, poisoned(stream, m);
  return data;
}

Payload FaultInjector::black_frame(const WireMessage& m) {
  auto image = io::decode<io::msg::CompressedImage>(m.data->data(), m.data->size());
  int w = 0, h = 0;
  io::jpeg_dimensions(image.data.data(), image.data.size(), m.topic, &w, &h);
  Payload& jpeg = black_jpeg_[{w, h}];
  if (!jpeg) {
    const std::vector<uint8_t> pixels(size_t(w) * h * 3, 0);
    jpeg = std::make_shared<const std::vector<uint8_t>>(io::encode_jpeg(pixels.data(), w, h));
  }
  image.data = *jpeg;
  return std::make_shared<const std::vector<uint8_t>>(io::encode(image));
}

Payload FaultInjector::sparse_sweep(const WireMessage& m) {
  auto cloud = io::decode<io::msg::PointCloud2>(m.data->data(), m.data->size());
  const size_t n = size_t{cloud.width} * cloud.height, step = cloud.point_step;
  std::vector<uint8_t> kept;
  kept.reserve((n / 20 + 1) * step);
  for (size_t i = 0; i < n; i += 20) kept.insert(kept.end(), cloud.data.begin() + i * step, cloud.data.begin() + (i + 1) * step);
  cloud.width = static_cast<uint32_t>(kept.size() / std::max<size_t>(step, 1));
  cloud.height = 1;
  cloud.row_step = cloud.width * cloud.point_step;
  cloud.data = std::move(kept);
  return std::make_shared<const std::vector<uint8_t>>(io::encode(cloud));
}

Payload FaultInjector::poisoned(runtime::StreamId stream, const WireMessage& m) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const uint8_t* d = m.data->data();
  const size_t size = m.data->size();
  switch (runtime::stream_kind(stream)) {
    case runtime::StreamKind::Imu: {
      auto imu = io::decode<io::msg::Imu>(d, size);
      imu.angular_velocity = {nan, nan, nan};
      imu.linear_acceleration = {nan, nan, nan};
      return std::make_shared<const std::vector<uint8_t>>(io::encode(imu));
    }
    case runtime::StreamKind::Odom: {
      auto odom = io::decode<io::msg::Odometry>(d, size);
      odom.twist.twist.linear.x = odom.twist.twist.angular.z = nan;
      odom.pose.pose.position.x = odom.pose.pose.position.y = nan;
      return std::make_shared<const std::vector<uint8_t>>(io::encode(odom));
    }
    default: {
      auto joints = io::decode<io::msg::JointState>(d, size);
      for (double& p : joints.position) p = nan;
      return std::make_shared<const std::vector<uint8_t>>(io::encode(joints));
    }
  }
}

void FaultInjector::release(int64_t now_ns, std::vector<WireMessage>* out) {
  while (!queue_.empty() && std::get<0>(queue_.begin()->first) <= now_ns) {
    out->push_back(std::move(queue_.begin()->second));
    queue_.erase(queue_.begin());
  }
}

}  // namespace sensvla::loop
