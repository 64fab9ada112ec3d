// What BEV pretraining reads of a sample: the compensated lidar cloud and
// the ground-truth BEV labels at t0, without the cameras (SampleAssembler
// always decodes both views; pretraining needs neither).
//
// The cloud is exactly SampleAssembler's: the same sweeps of the window
// (t0 - lidar_window, t0], read in the same log-time order and moved into
// lidar_front at t0 by the same compensate_sweep, so the points an encoder
// is pretrained on are the points the policy feeds it. The labels come from
// the latest /ground_truth/bev map at or before t0 (at most `max_age` old),
// read in the same pass and resampled by bev_labels.h with the odometry
// poses of lidar_front at the map stamp and at t0. Torch-free.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "core/config.h"
#include "data/bev_labels.h"
#include "data/recording.h"

namespace sensvla::io {
class McapReader;
namespace msg {
struct Image;
struct PointCloud2;
}  // namespace msg
}  // namespace sensvla::io

namespace sensvla::data {

// The /ground_truth/bev messages of one recording, stamp order.
struct BevIndex {
  std::vector<int64_t> stamps;   // header stamps, ns, ascending
  std::vector<MessageRef> refs;  // where each one lies in the file
};

// One pass over the topic, decoding each message up to its encoding. An
// empty index means the recording has no ground truth; a map whose size or
// encoding does not fit `grid`, or a stamp not after the previous one, is a
// BadInput naming the file and offset.
BevIndex index_ground_truth_bev(const std::string& path, const GroundTruthGrid& grid = {});

// Index of the map a sample at t0 uses: the latest with stamp <= t0 and
// t0 - stamp <= max_age_ns, or -1.
int64_t bev_map_for(const BevIndex& index, int64_t t0, int64_t max_age_ns);

// One per worker thread (it keeps its own reader and buffers).
class BevSampleAssembler {
 public:
  BevSampleAssembler(std::shared_ptr<const Recording> recording, std::shared_ptr<const BevIndex> index,
                     DataConfig config, GroundTruthGrid source = {});
  ~BevSampleAssembler();

  // points: (N, 5) x, y, z (lidar_front at t0), intensity, time lag, as
  // Sample::points; labels on `grid` from map `map` (bev_map_for).
  void assemble(int64_t t0, int64_t map, const LabelGrid& grid, std::vector<float>* points, BevLabelMap* labels);

  const Recording& recording() const { return *recording_; }

 private:
  std::shared_ptr<const Recording> recording_;
  std::shared_ptr<const BevIndex> index_;
  DataConfig config_;
  GroundTruthGrid source_;
  std::unique_ptr<io::McapReader> reader_;
  std::unique_ptr<io::msg::PointCloud2> cloud_;  // reused decode buffers
  std::unique_ptr<io::msg::Image> image_;
  GroundTruthBev map_;
};

}  // namespace sensvla::data
