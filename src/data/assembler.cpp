// Camera frames and compensated lidar of a sample (see assembler.h).
#include "data/assembler.h"

#include <algorithm>
#include <cmath>
#include <cstring>

#include "core/error.h"
#include "core/timer.h"
#include "data/sync.h"
#include "io/mcap_reader.h"
#include "io/pointcloud.h"
#include "io/ros_messages.h"

namespace sensvla::data {

void compensate_sweep(const Recording& r, const io::msg::PointCloud2& cloud, const Pose& sensor_in_base,
                      const Pose& odom_to_lf, int64_t t0, std::vector<float>* out) {
  io::PointCloudView view(cloud);
  const size_t n = view.size();
  std::vector<float> f[5];
  const char* names[5] = {"x", "y", "z", "intensity", "t"};
  for (int k = 0; k < 5; ++k) {
    f[k].resize(n);
    view.read_floats(view.require_field(names[k]), f[k].data());
  }
  const int64_t stamp = static_cast<int64_t>(io::time_to_ns(cloud.header.stamp));
  // Points of one sweep share few odometry intervals; reuse the pose for
  // points with the same time (a spinning lidar fires columns at once).
  int64_t cached_t = -1;
  Pose to_lf;
  // Room for every point first, cut to the kept ones after: one size
  // change per sweep instead of a five-float insert per point.
  const size_t base = out->size();
  out->resize(base + n * 5);
  float* o = out->data() + base;
  for (size_t i = 0; i < n; ++i) {
    if (!std::isfinite(f[0][i]) || !std::isfinite(f[1][i]) || !std::isfinite(f[2][i]) || !std::isfinite(f[4][i]))
      continue;
    const int64_t tp = stamp + seconds_ns(static_cast<double>(f[4][i]));
    if (tp > t0) continue;
    if (tp != cached_t) {
      to_lf = compose(odom_to_lf, compose(odom_pose_at(r, tp), sensor_in_base));
      cached_t = tp;
    }
    const Vec3 p = to_lf.apply({f[0][i], f[1][i], f[2][i]});
    o[0] = static_cast<float>(p[0]);
    o[1] = static_cast<float>(p[1]);
    o[2] = static_cast<float>(p[2]);
    o[3] = f[3][i];
    o[4] = static_cast<float>(static_cast<double>(t0 - tp) * 1e-9);
    o += 5;
  }
  out->resize(static_cast<size_t>(o - out->data()));
}

io::ReadOptions covering_read(const std::vector<WantedMessage>& wanted) {
  io::ReadOptions read;
  read.start_time = UINT64_MAX;
  read.end_time = 0;
  for (const auto& w : wanted) {
    read.start_time = std::min(read.start_time, w.ref.log_time);
    read.end_time = std::max(read.end_time, w.ref.log_time);
    if (std::find(read.topics.begin(), read.topics.end(), w.topic) == read.topics.end()) read.topics.push_back(w.topic);
  }
  read.prefetch = false;
  return read;
}

namespace {

class FileMessageSource : public MessageSource {
 public:
  FileMessageSource(std::string path, std::shared_ptr<io::ChunkCache> chunk_cache)
      : path_(std::move(path)), chunk_cache_(std::move(chunk_cache)) {}

  size_t fetch(const std::vector<WantedMessage>& wanted, const Found& found) override {
    if (!reader_) {
      io::ReaderOptions options;
      options.chunk_cache = chunk_cache_;
      reader_ = io::McapReader::open(path_, options);
    }
    size_t count = 0;
    reader_->read_messages(covering_read(wanted), [&](const io::MessageView& m) {
      for (size_t i = 0; i < wanted.size(); ++i) {
        const WantedMessage& w = wanted[i];
        if (w.ref.sequence != m.sequence || w.ref.log_time != m.log_time || w.topic != m.channel->topic) continue;
        ++count;
        found(i, m.data, m.size, path_ + ": " + w.topic + " message at offset " + std::to_string(m.end_offset));
        break;
      }
    });
    return count;
  }

 private:
  std::string path_;
  std::shared_ptr<io::ChunkCache> chunk_cache_;
  std::unique_ptr<io::McapReader> reader_;
};

}  // namespace

std::unique_ptr<MessageSource> file_message_source(std::string path, std::shared_ptr<io::ChunkCache> chunk_cache) {
  return std::make_unique<FileMessageSource>(std::move(path), std::move(chunk_cache));
}

SampleAssembler::SampleAssembler(std::shared_ptr<const Recording> recording, DataConfig config,
                                 std::shared_ptr<io::ChunkCache> chunk_cache)
    : SampleAssembler(recording, config, file_message_source(recording->path, std::move(chunk_cache))) {}

SampleAssembler::SampleAssembler(std::shared_ptr<const Recording> recording, DataConfig config,
                                 std::unique_ptr<MessageSource> source)
    : recording_(std::move(recording)),
      config_(config),
      source_(std::move(source)),
      cloud_(std::make_unique<io::msg::PointCloud2>()) {}

SampleAssembler::~SampleAssembler() = default;

void SampleAssembler::assemble(int64_t t0, Sample* out, bool with_lidar, StageTimes* times, bool with_actions) {
  const Recording& r = *recording_;
  Stopwatch watch;
  assemble_lowdim(r, t0, config_, out, with_actions);
  if (times) times->lowdim_s += watch.seconds();
  std::vector<WantedMessage> wanted;
  for (int i = 0; i < Topics::kCameras; ++i) {
    const int64_t k = last_at_or_before(r.camera[i].stamps, t0);
    if (k < 0) throw_bad_input(r.path + ": no camera frame at or before t0 = " + std::to_string(t0));
    const MessageRef& ref = r.camera[i].values[k];
    wanted.push_back({ref.raw_image ? Topics::camera_raw[i] : Topics::camera_compressed[i], ref, i, -1});
  }
  if (with_lidar) {
    const int64_t lo = t0 - seconds_ns(config_.lidar_window_s);
    for (int i = 0; i < Topics::kLidars; ++i) {
      const auto& s = r.lidar[i];
      for (int64_t k = last_at_or_before(s.stamps, lo) + 1; k <= last_at_or_before(s.stamps, t0); ++k)
        wanted.push_back({Topics::lidar[i], s.values[k], -1, i});
    }
  }
  out->points.clear();
  out->cameras_present = true;
  read_heavy(wanted, out, with_lidar, times);
  if (times) ++times->samples;
}

namespace {

void decode_camera(const uint8_t* data, size_t size, bool raw, const std::string& where, io::RgbImage* into) {
  if (!raw) {
    const auto image = io::decode<io::msg::CompressedImage>(data, size);
    io::decode_jpeg_into(image.data.data(), image.data.size(), where, into);
    return;
  }
  const auto image = io::decode<io::msg::Image>(data, size);
  into->width = static_cast<int>(image.width);
  into->height = static_cast<int>(image.height);
  into->pixels.resize(size_t{image.width} * image.height * 3);
  for (uint32_t y = 0; y < image.height; ++y)
    std::memcpy(into->pixels.data() + size_t{y} * image.width * 3, image.data.data() + size_t{y} * image.step,
                size_t{image.width} * 3);
}

}  // namespace

void SampleAssembler::read_heavy(const std::vector<WantedMessage>& wanted, Sample* out, bool with_lidar, StageTimes* times) {
  const Recording& r = *recording_;
  const int64_t t0 = out->t0_ns;
  const Pose odom_to_lf = with_lidar ? inverse(compose(odom_pose_at(r, t0), frame_pose(r, r.lidar_frame[0]))) : Pose{};
  Stopwatch watch;
  double inner = 0;  // decode + lidar time inside the fetch callback
  const size_t found = source_->fetch(wanted, [&](size_t i, const uint8_t* data, size_t size, const std::string& where) {
    const WantedMessage& w = wanted[i];
    Stopwatch stage;
    if (w.camera >= 0) {
      decode_camera(data, size, w.ref.raw_image, where, &out->cameras[w.camera]);
      if (times) times->decode_s += stage.seconds();
    } else if (with_lidar) {
      io::decode_into(data, size, cloud_.get());
      const double decoded = stage.seconds();
      compensate_sweep(r, *cloud_, frame_pose(r, r.lidar_frame[w.lidar]), odom_to_lf, t0, &out->points);
      if (times) times->lidar_s += stage.seconds() - decoded;
      inner -= decoded;  // CDR decode of the sweep counts as read
    }
    inner += stage.seconds();
  });
  if (times) times->read_s += watch.seconds() - inner;
  if (found != wanted.size())
    throw_bad_input(r.path + ": sample at t0 = " + std::to_string(t0) + ": " + std::to_string(wanted.size() - found) +
                    " indexed message(s) could not be read back (file changed since indexing?)");
}

}  // namespace sensvla::data
