// libFuzzer target: the CDR decoders of every SPEC §2 message type on
// arbitrary bytes (byte 0 picks the type, the rest is the message). A decoder
// must either throw sensvla::Error or return a message; a returned message
// must re-encode deterministically: encode(decode(encode(m))) == encode(m),
// in both byte orders.
#include <cstddef>
#include <cstdint>
#include <vector>

#include "core/error.h"
#include "io/pointcloud.h"
#include "io/ros_messages.h"

using namespace sensvla::io;

namespace {

template <class T>
void round_trip(const uint8_t* data, size_t size) {
  T m = decode<T>(data, size);
  for (bool be : {false, true}) {
    std::vector<uint8_t> once = encode(m, be);
    T again = decode<T>(once.data(), once.size());
    if (encode(again, be) != once) __builtin_trap();
  }
  to_json(m);
  if constexpr (std::is_same_v<T, msg::PointCloud2>) {
    // Field access on whatever layout the input claims.
    try {
      // A cloud without fields may claim any number of zero-byte points,
      // so the bulk read is bounded by the input's size, not by the claim.
      PointCloudView view(m);
      std::vector<float> out(view.size() < (1u << 16) ? view.size() : 0);
      for (size_t f = 0; f < m.fields.size(); ++f) {
        if (view.size() > 0) view.get(view.size() - 1, static_cast<int>(f), m.fields[f].count ? m.fields[f].count - 1 : 0);
        if (view.size() < (1u << 16)) view.read_floats(static_cast<int>(f), out.data());
      }
    } catch (const sensvla::Error&) {
    }
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size == 0) return 0;
  const uint8_t* p = data + 1;
  const size_t n = size - 1;
  try {
    switch (data[0] % 13) {
      case 0: round_trip<msg::Time>(p, n); break;
      case 1: round_trip<msg::Header>(p, n); break;
      case 2: round_trip<msg::String>(p, n); break;
      case 3: round_trip<msg::PointCloud2>(p, n); break;
      case 4: round_trip<msg::CompressedImage>(p, n); break;
      case 5: round_trip<msg::Image>(p, n); break;
      case 6: round_trip<msg::CameraInfo>(p, n); break;
      case 7: round_trip<msg::Imu>(p, n); break;
      case 8: round_trip<msg::JointState>(p, n); break;
      case 9: round_trip<msg::Odometry>(p, n); break;
      case 10: round_trip<msg::TransformStamped>(p, n); break;
      case 11: round_trip<msg::TFMessage>(p, n); break;
      case 12: round_trip<msg::LoaderCommand>(p, n); break;
    }
  } catch (const sensvla::Error&) {
  }
  return 0;
}
