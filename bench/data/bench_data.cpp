// Benchmark: the dataset pipeline on recordings shaped like the simulator's
// demo preset (docs/sim.md: two 16 x 512 lidars at 10 Hz, two 128 x 96 JPEG
// cameras at 15 Hz, three IMUs at 100 Hz, odometry/joints/commands at 25 Hz),
// synthesised here — or, with --data DIR, on real recordings (e.g. the output
// of `sensvla simulate --preset demo`).
//
// Prints: index time per recording, built and from the cache; loader samples
// per second with 1 and 2 worker threads (full samples: both cameras decoded,
// lidar accumulated over 0.5 s with per-point ego-motion compensation,
// normalised, collated into tensors); time per sample by stage (read = MCAP
// read + CDR decode, decode = JPEG, lidar = compensation, lowdim = state,
// history and chunk); and, as the reference measured in the same run, the
// bare reader: every message of the sample's time range read and
// CDR-decoded without assembly, per sample.
//
//   bench_data [--data DIR] [--sequences N] [--seconds S] [--batches B] [--json]
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <map>
#include <unistd.h>
#include <random>
#include <string>

#include <nlohmann/json.hpp>

#include "core/timer.h"
#include "data/dataset.h"
#include "data/loader.h"
#include "io/image_codec.h"
#include "io/mcap_reader.h"
#include "io/mcap_writer.h"
#include "io/pointcloud.h"
#include "io/ros_messages.h"

namespace {

using namespace sensvla;
using namespace sensvla::io;

constexpr int64_t kStart = 1'000'000'000'000;

msg::Quaternion yaw_quat(double yaw) { return {0, 0, std::sin(yaw / 2), std::cos(yaw / 2)}; }

// 16 rings x 512 columns around the sensor; the columns of a sweep fire in
// turn over 0.1 s (per-point t), ranges from a box-shaped pit wall.
msg::PointCloud2 sweep(std::mt19937& rng, const char* frame, int64_t stamp) {
  msg::PointCloud2 c = make_point_cloud({{"x"}, {"y"}, {"z"}, {"intensity"}, {"t"}, {"ring", msg::PointField::UINT16}}, 16 * 512);
  c.header = {time_from_ns(stamp), frame};
  std::normal_distribution<float> noise(0, 0.02f);
  for (int col = 0; col < 512; ++col) {
    const float az = 6.2831853f * col / 512;
    const float range = std::min(30.f / std::max(std::abs(std::cos(az)), 0.05f), 25.f / std::max(std::abs(std::sin(az)), 0.05f));
    for (int ring = 0; ring < 16; ++ring) {
      const float el = (-15.f + 2.f * ring) * 0.0174533f, r = std::min(range, 80.f) + noise(rng);
      const size_t i = static_cast<size_t>(col * 16 + ring);
      set_point_field(c, i, 0, r * std::cos(el) * std::cos(az));
      set_point_field(c, i, 1, r * std::cos(el) * std::sin(az));
      set_point_field(c, i, 2, r * std::sin(el));
      set_point_field(c, i, 3, static_cast<double>(rng() % 256));
      set_point_field(c, i, 4, 0.1 * col / 512);
      set_point_field(c, i, 5, ring);
    }
  }
  return c;
}

void write_recording(const std::string& path, double seconds, int seq) {
  std::mt19937 rng(seq);
  McapWriter w(path);
  w.write_metadata({"sensvla", {{"scenario", seq % 2 ? "driving" : "loading"}, {"seed", std::to_string(seq)}}});
  auto ch = [&](auto tag, const char* topic) { return add_ros2_channel<decltype(tag)>(w, topic); };
  const uint16_t tf = ch(msg::TFMessage{}, "/tf_static"), prompt = ch(msg::String{}, "/task/prompt");
  const uint16_t cmd = ch(msg::LoaderCommand{}, "/vehicle/command"), odom = ch(msg::Odometry{}, "/vehicle/odom");
  const uint16_t joints = ch(msg::JointState{}, "/vehicle/joints");
  const char* imu_topics[3] = {"/sensors/imu_front", "/sensors/imu_rear", "/sensors/imu_cab"};
  const char* frames[7] = {"imu_front", "imu_rear", "imu_cab", "camera_front", "camera_rear", "lidar_front", "lidar_rear"};
  uint16_t imu[3], cam[2], info[2], lidar[2];
  for (int i = 0; i < 3; ++i) imu[i] = ch(msg::Imu{}, imu_topics[i]);
  const char* cams[2] = {"camera_front", "camera_rear"};
  for (int i = 0; i < 2; ++i) {
    cam[i] = ch(msg::CompressedImage{}, (std::string("/sensors/") + cams[i] + "/image/compressed").c_str());
    info[i] = ch(msg::CameraInfo{}, (std::string("/sensors/") + cams[i] + "/camera_info").c_str());
    lidar[i] = ch(msg::PointCloud2{}, i ? "/sensors/lidar_rear/points" : "/sensors/lidar_front/points");
  }
  auto put = [&](uint16_t channel, int64_t t, const auto& m) {
    const auto bytes = encode(m);
    w.write_message(channel, static_cast<uint64_t>(t), static_cast<uint64_t>(t), bytes.data(), bytes.size());
  };
  msg::TFMessage tfm;
  for (const char* f : frames) tfm.transforms.push_back({{{}, "base_link"}, f, {{-1.0, 0, 2.5}, yaw_quat(0)}});
  put(tf, kStart, tfm);
  put(prompt, kStart, msg::String{"load the truck at the dump target"});
  std::vector<uint8_t> rgb(128 * 96 * 3);
  std::vector<std::vector<uint8_t>> jpegs;
  for (int v = 0; v < 4; ++v) {
    for (auto& b : rgb) b = static_cast<uint8_t>(rng() % 64 + 96);
    jpegs.push_back(encode_jpeg(rgb.data(), 128, 96, 85));
  }
  // One merged timeline on the 1 ms grid, in log-time order.
  for (int64_t ms = 0; ms < static_cast<int64_t>(seconds * 1000); ++ms) {
    const int64_t t = kStart + ms * 1'000'000;
    const double s = ms * 1e-3, yaw = 0.2 * s;
    if (ms % 10 == 0)
      for (int i = 0; i < 3; ++i) {
        msg::Imu m;
        m.header = {time_from_ns(t), frames[i]};
        m.linear_acceleration = {0.1, 0.3, 9.81};
        m.angular_velocity = {0, 0, 0.2};
        put(imu[i], t, m);
      }
    if (ms % 40 == 0) {
      put(cmd, t, msg::LoaderCommand{{time_from_ns(t), ""}, 1.5, 0.1, 0.02, -0.01});
      msg::Odometry o;
      o.header = {time_from_ns(t), "odom"};
      o.pose.pose.position = {7.5 * std::sin(yaw), 7.5 * (1 - std::cos(yaw)), 0};
      o.pose.pose.orientation = yaw_quat(yaw);
      o.twist.twist.linear.x = 1.5;
      o.twist.twist.angular.z = 0.2;
      put(odom, t, o);
      put(joints, t, msg::JointState{{time_from_ns(t), ""}, {"articulation", "boom", "bucket"}, {0.1, 0.2, 0.3}, {}, {}});
    }
    if (ms % 1000 == 0)
      for (int i = 0; i < 2; ++i) {
        msg::CameraInfo c;
        c.header = {time_from_ns(t), cams[i]};
        c.height = 96;
        c.width = 128;
        put(info[i], t, c);
      }
    if (ms % 67 == 3)
      for (int i = 0; i < 2; ++i) put(cam[i], t, msg::CompressedImage{{time_from_ns(t), cams[i]}, "jpeg", jpegs[(ms + i) % 4]});
    if (ms % 100 == 5) put(lidar[0], t, sweep(rng, "lidar_front", t));
    if (ms % 100 == 55) put(lidar[1], t, sweep(rng, "lidar_rear", t));
  }
  w.close();
}

struct LoaderRun {
  double samples_per_s = 0;
  data::StageTimes times;
  int64_t samples = 0;
};

LoaderRun run_loader(const data::Dataset& d, std::shared_ptr<const NormStats> stats, int workers, int batches) {
  data::LoaderOptions o;
  o.batch_size = 8;
  o.workers = workers;
  o.prefetch = 4;
  data::Loader loader(d, stats, o);
  Stopwatch watch;
  LoaderRun r;
  for (int b = 0; b < batches; ++b) {
    auto batch = loader.next();
    if (!batch) break;
    r.samples += batch->size();
  }
  r.samples_per_s = static_cast<double>(r.samples) / watch.seconds();
  r.times = loader.times();
  return r;
}

// The reference: the bare reader over each sample's heavy-message time range
// (0.5 s of lidar and the newest camera frames), every message CDR-decoded.
double bare_read_per_sample(const data::Dataset& d, int samples) {
  const auto refs = d.samples(data::Split::Train);
  std::map<int, std::unique_ptr<McapReader>> readers;
  msg::PointCloud2 cloud;
  Stopwatch watch;
  int n = 0;
  for (size_t k = 0; k < refs.size() && n < samples; k += std::max<size_t>(1, refs.size() / samples), ++n) {
    auto& reader = readers[refs[k].sequence];
    if (!reader) reader = McapReader::open(d.sequences()[refs[k].sequence].path);
    ReadOptions ro;
    ro.start_time = static_cast<uint64_t>(refs[k].t0 - 500'000'000);
    ro.end_time = static_cast<uint64_t>(refs[k].t0);
    ro.topics = {"/sensors/lidar_front/points", "/sensors/lidar_rear/points", "/sensors/camera_front/image/compressed",
                 "/sensors/camera_rear/image/compressed"};
    ro.prefetch = false;
    reader->read_messages(ro, [&](const MessageView& m) {
      if (m.channel->topic.find("points") != std::string::npos) decode_into(m.data, m.size, &cloud);
      else (void)decode<msg::CompressedImage>(m.data, m.size);
    });
  }
  return watch.seconds() / std::max(1, n);
}

}  // namespace

int main(int argc, char** argv) {
  std::string dir;
  int sequences = 3, batches = 12;
  double seconds = 20;
  bool json = false;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto value = [&] { return i + 1 < argc ? std::string(argv[++i]) : std::string(); };
    if (a == "--data") dir = value();
    else if (a == "--sequences") sequences = std::stoi(value());
    else if (a == "--seconds") seconds = std::stod(value());
    else if (a == "--batches") batches = std::stoi(value());
    else if (a == "--json") json = true;
    else {
      std::fprintf(stderr, "usage: bench_data [--data DIR] [--sequences N] [--seconds S] [--batches B] [--json]\n");
      return 2;
    }
  }
  const bool synthetic = dir.empty();
  if (synthetic) {
    dir = (std::filesystem::temp_directory_path() / ("sensvla-bench-data-" + std::to_string(getpid()))).string();
    std::filesystem::create_directories(dir);
    for (int s = 0; s < sequences; ++s) write_recording(dir + "/seq_" + std::to_string(s) + ".mcap", seconds, s);
  }
  try {
    std::filesystem::remove_all(dir + "/index");
    data::DatasetOptions o;
    o.dir = dir;
    o.quiet = true;
    o.config.val_fraction = 0;
    Stopwatch w;
    data::Dataset built(o);
    const double index_s = w.seconds();
    w = Stopwatch();
    data::Dataset cached(o);
    const double cached_s = w.seconds();
    const auto stats = std::make_shared<const NormStats>(built.compute_stats());
    const size_t n_seq = built.sequences().size();
    // Every recording's time series in memory first, so neither timed run
    // pays the load (the first would, the second would find them loaded).
    w = Stopwatch();
    for (size_t i = 0; i < n_seq; ++i) cached.recording(static_cast<int>(i));
    const double load_s = w.seconds();
    const LoaderRun one = run_loader(cached, stats, 1, batches), two = run_loader(cached, stats, 2, batches);
    const double bare = bare_read_per_sample(built, 64);
    const data::StageTimes& t = one.times;
    const double per = 1e3 / std::max<int64_t>(1, t.samples);
    nlohmann::json j = {
        {"data", synthetic ? "synthetic demo-preset recordings" : dir},
        {"sequences", n_seq},
        {"samples", built.report()["samples"]},
        {"index_s_per_recording", index_s / n_seq},
        {"index_cached_s_per_recording", cached_s / n_seq},
        {"recording_load_s_per_recording", load_s / n_seq},
        {"loader_samples_per_s", {{"workers_1", one.samples_per_s}, {"workers_2", two.samples_per_s}}},
        {"scaling_2_vs_1", two.samples_per_s / one.samples_per_s},
        {"ms_per_sample_1_worker",
         {{"read", t.read_s * per}, {"decode", t.decode_s * per}, {"lidar", t.lidar_s * per}, {"lowdim", t.lowdim_s * per},
          {"transforms", t.transform_s * per}, {"collate", t.collate_s * per},
          {"total", 1e3 / one.samples_per_s}}},
        {"reference_bare_read_ms_per_sample", bare * 1e3},
        {"assembly_vs_bare_read", (1.0 / one.samples_per_s) / bare},
    };
    if (json) {
      std::printf("%s\n", j.dump(2).c_str());
    } else {
      std::printf("dataset pipeline on %s: %zu sequences, %lld train samples\n", j["data"].get<std::string>().c_str(), n_seq,
                  static_cast<long long>(j["samples"]["train"].get<int64_t>()));
      std::printf("  index: %.3f s per recording built, %.4f s from the cache (%.0fx)\n", index_s / n_seq,
                  cached_s / n_seq, index_s / cached_s);
      std::printf("  recording load for assembly: %.3f s per recording (once per dataset, shared by the workers; 0 when the index was just built)\n", load_s / n_seq);
      std::printf("  loader: %.1f samples/s with 1 worker, %.1f with 2 (%.2fx)\n", one.samples_per_s, two.samples_per_s,
                  two.samples_per_s / one.samples_per_s);
      std::printf("  per sample (1 worker): read %.2f ms, jpeg decode %.2f ms, lidar accumulation %.2f ms, lowdim %.3f ms,"
                  " transforms %.3f ms, collate %.2f ms\n",
                  t.read_s * per, t.decode_s * per, t.lidar_s * per, t.lowdim_s * per, t.transform_s * per,
                  t.collate_s * per);
      std::printf("  reference, bare MCAP read + CDR decode of the same range: %.2f ms per sample (assembly %.2fx of it)\n",
                  bare * 1e3, (1.0 / one.samples_per_s) / bare);
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "bench_data: %s\n", e.what());
    if (synthetic) std::filesystem::remove_all(dir);
    return 2;
  }
  if (synthetic) std::filesystem::remove_all(dir);
  return 0;
}
