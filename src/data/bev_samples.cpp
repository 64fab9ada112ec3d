// Lidar cloud + BEV labels of a sample, cameras left out (see bev_samples.h).
#include "data/bev_samples.h"

#include <algorithm>

#include "core/error.h"
#include "data/assembler.h"
#include "data/sample.h"
#include "data/sync.h"
#include "io/cdr.h"
#include "io/mcap_reader.h"
#include "io/ros_messages.h"

namespace sensvla::data {

BevIndex index_ground_truth_bev(const std::string& path, const GroundTruthGrid& grid) {
  auto reader = io::McapReader::open(path);
  io::ReadOptions read;
  read.topics = {kGroundTruthBevTopic};
  BevIndex index;
  reader->read_messages(read, [&](const io::MessageView& m) {
    const std::string where = path + ": offset " + std::to_string(m.end_offset) + ": " + kGroundTruthBevTopic;
    if (m.schema && m.schema->name != "sensor_msgs/msg/Image") {
      throw_bad_input(where + ": expected type sensor_msgs/msg/Image, found " + m.schema->name);
    }
    io::CdrReader cdr(m.data, m.size, "sensor_msgs/msg/Image");
    io::msg::Header h;
    uint32_t height = 0, width = 0;
    std::string encoding;
    cdr.read(h.stamp.sec, "header.stamp.sec");
    cdr.read(h.stamp.nanosec, "header.stamp.nanosec");
    cdr.read(h.frame_id, "header.frame_id");
    cdr.read(height, "height");
    cdr.read(width, "width");
    cdr.read(encoding, "encoding");
    if (encoding != "16SC2" && encoding != "32FC3") {
      throw_bad_input(where + ": encoding: expected '16SC2' or '32FC3', found '" + encoding + "'");
    }
    if (static_cast<int64_t>(width) != grid.width || static_cast<int64_t>(height) != grid.height) {
      throw_bad_input(where + ": size: expected " + std::to_string(grid.width) + " x " + std::to_string(grid.height) +
                      " cells (the simulator's default grid), found " + std::to_string(width) + " x " +
                      std::to_string(height));
    }
    const int64_t stamp = static_cast<int64_t>(io::time_to_ns(h.stamp));
    if (!index.stamps.empty() && stamp <= index.stamps.back()) {
      throw_bad_input(where + ": stamp " + std::to_string(stamp) + " not after the previous map's " +
                      std::to_string(index.stamps.back()));
    }
    index.stamps.push_back(stamp);
    index.refs.push_back({m.log_time, m.sequence, false});
  });
  return index;
}

int64_t bev_map_for(const BevIndex& index, int64_t t0, int64_t max_age_ns) {
  const int64_t k = last_at_or_before(index.stamps, t0);
  return k >= 0 && t0 - index.stamps[k] <= max_age_ns ? k : -1;
}

BevSampleAssembler::BevSampleAssembler(std::shared_ptr<const Recording> recording, std::shared_ptr<const BevIndex> index,
                                       DataConfig config, GroundTruthGrid source)
    : recording_(std::move(recording)),
      index_(std::move(index)),
      config_(config),
      source_(source),
      cloud_(std::make_unique<io::msg::PointCloud2>()),
      image_(std::make_unique<io::msg::Image>()) {}

BevSampleAssembler::~BevSampleAssembler() = default;

void BevSampleAssembler::assemble(int64_t t0, int64_t map, const LabelGrid& grid, std::vector<float>* points,
                                  BevLabelMap* labels) {
  const Recording& r = *recording_;
  if (map < 0 || map >= static_cast<int64_t>(index_->refs.size())) {
    throw_internal("BevSampleAssembler: map index " + std::to_string(map) + " out of range");
  }
  // The sweeps SampleAssembler takes (same window, same order), plus the map.
  std::vector<WantedMessage> wanted;  // lidar -1: the BEV map
  const int64_t lo = t0 - seconds_ns(config_.lidar_window_s);
  for (int i = 0; i < Topics::kLidars; ++i) {
    const auto& s = r.lidar[i];
    for (int64_t k = last_at_or_before(s.stamps, lo) + 1; k <= last_at_or_before(s.stamps, t0); ++k)
      wanted.push_back({Topics::lidar[i], s.values[k], -1, i});
  }
  wanted.push_back({kGroundTruthBevTopic, index_->refs[map], -1, -1});
  const io::ReadOptions read = covering_read(wanted);
  if (!reader_) reader_ = io::McapReader::open(r.path);
  const Pose lf_in_base = frame_pose(r, r.lidar_frame[0]);
  const Pose odom_to_lf = inverse(compose(odom_pose_at(r, t0), lf_in_base));
  points->clear();
  size_t found = 0;
  bool have_map = false;
  reader_->read_messages(read, [&](const io::MessageView& m) {
    for (const auto& w : wanted) {
      if (w.ref.sequence != m.sequence || w.ref.log_time != m.log_time || m.channel->topic != w.topic) continue;
      ++found;
      if (w.lidar >= 0) {
        io::decode_into(m.data, m.size, cloud_.get());
        compensate_sweep(r, *cloud_, frame_pose(r, r.lidar_frame[w.lidar]), odom_to_lf, t0, points);
      } else {
        io::decode_into(m.data, m.size, image_.get());
        decode_ground_truth_bev(*image_, source_, r.lidar_frame[0],
                                r.path + ": offset " + std::to_string(m.end_offset) + ": " + kGroundTruthBevTopic,
                                &map_);
        have_map = true;
      }
      break;
    }
  });
  if (found != wanted.size() || !have_map) {
    throw_bad_input(r.path + ": sample at t0 = " + std::to_string(t0) + ": " + std::to_string(wanted.size() - found) +
                    " indexed message(s) could not be read back (file changed since indexing?)");
  }
  const Pose odom_from_map = compose(odom_pose_at(r, map_.stamp_ns), lf_in_base);
  resample_ground_truth_bev(map_, source_, odom_from_map, inverse(odom_to_lf), grid, labels);
}

}  // namespace sensvla::data
