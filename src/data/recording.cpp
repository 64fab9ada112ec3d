// Loading a recording for time sync (see recording.h).
#include "data/recording.h"

#include <filesystem>

#include "core/error.h"
#include "data/recording_builder.h"
#include "io/mcap_reader.h"

namespace sensvla::data {

const std::array<const char*, Topics::kCameras> Topics::camera_compressed = {
    "/sensors/camera_front/image/compressed", "/sensors/camera_rear/image/compressed"};
const std::array<const char*, Topics::kCameras> Topics::camera_raw = {"/sensors/camera_front/image",
                                                                       "/sensors/camera_rear/image"};
const std::array<const char*, Topics::kCameras> Topics::camera_info = {"/sensors/camera_front/camera_info",
                                                                        "/sensors/camera_rear/camera_info"};
const std::array<const char*, Topics::kLidars> Topics::lidar = {"/sensors/lidar_front/points",
                                                                 "/sensors/lidar_rear/points"};
const std::array<const char*, Topics::kImus> Topics::imu = {"/sensors/imu_front", "/sensors/imu_rear",
                                                             "/sensors/imu_cab"};
const char* const Topics::odom = "/vehicle/odom";
const char* const Topics::joints = "/vehicle/joints";
const char* const Topics::command = "/vehicle/command";
const char* const Topics::tf_static = "/tf_static";
const char* const Topics::prompt = "/task/prompt";

Recording load_recording(const std::string& path) {
  Recording r;
  r.path = path;
  r.name = std::filesystem::path(path).stem().string();
  io::ReaderOptions reader_options;
  auto reader = io::McapReader::open(path, reader_options);
  for (const auto& p : reader->problems())
    r.problems.push_back(path + ": offset " + std::to_string(p.offset) + ": " + p.message);
  for (const auto& m : reader->metadata())
    if (m.name == "sensvla") r.metadata = {m.metadata.begin(), m.metadata.end()};
  if (r.metadata.count("scenario")) r.task_group = r.metadata["scenario"];

  RecordingBuilder builder(&r);
  io::ReadOptions read;
  read.order = io::ReadOptions::Order::File;  // the recorder's order: backwards stamps stay visible
  const size_t known_problems = reader->problems().size();
  reader->read_messages(read, [&](const io::MessageView& m) { builder.add(m); });
  for (size_t i = known_problems; i < reader->problems().size(); ++i)
    r.problems.push_back(path + ": offset " + std::to_string(reader->problems()[i].offset) + ": " +
                         reader->problems()[i].message);
  return r;
}

const Pose& frame_pose(const Recording& r, const std::string& frame) {
  auto it = r.frames.find(frame);
  if (it == r.frames.end()) throw_bad_input(r.path + ": no /tf_static extrinsics for frame '" + frame + "'");
  return it->second;
}

}  // namespace sensvla::data
