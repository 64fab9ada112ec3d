// Benchmark: MCAP I/O on a recording of >= 500 MB shaped like SPEC §2 (two
// lidars at 10 Hz, two cameras at 15 Hz, three IMUs at 100 Hz, odometry,
// joints and commands at 25 Hz), zstd-chunked as the writer does by default.
//
//  - write: the same messages written uncompressed (stored chunks), MB/s of
//    file bytes, with the final fsync timed separately (target >= 300 MB/s);
//  - topic read: indexed read of every message of one topic;
//  - full decode: every message of the file read and CDR-decoded into its
//    struct; MB/s of file bytes;
// and the same two reads by @mcap/core + rosmsg2-serialization in node
// (scripts/mcap/bench_read.cjs) on the same, page-cache-warm file, in the
// same run (target: >= 5x). Files live in $TMPDIR and are removed.
//
//   bench_mcap [--size-mb N] [--dir DIR] [--repeats R] [--topic T] [--no-node] [--json]
//              [--file F]   (read benchmarks only, on an existing recording F, kept)
//              [--keep]     (keep the generated zstd recording, print its path)
#include <sys/resource.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <map>
#include <random>
#include <string>

#include <nlohmann/json.hpp>

#include "core/build_paths.h"
#include "core/timer.h"
#include "io/mcap_reader.h"
#include "io/mcap_writer.h"
#include "io/pointcloud.h"
#include "io/ros_messages.h"

namespace {

using namespace sensvla;
using namespace sensvla::io;

struct Encoded {
  std::string topic, type;
  double rate_hz;
  std::vector<std::vector<uint8_t>> variants;  // a few distinct messages, reused in turn
};

msg::Header header(const char* frame) { return {{0, 0}, frame}; }

// Lidar sweeps: points on rings around the sensor with a little noise, so
// the data compresses the way real float clouds do (a little), not like zeros.
std::vector<uint8_t> lidar_sweep(std::mt19937& rng, uint32_t points, const char* frame) {
  msg::PointCloud2 c = make_point_cloud({{"x"}, {"y"}, {"z"}, {"intensity"}, {"t"}, {"ring", msg::PointField::UINT16}}, points);
  c.header = header(frame);
  std::normal_distribution<float> noise(0, 0.02f);
  for (uint32_t i = 0; i < points; ++i) {
    const float ring = static_cast<float>(i % 32), az = 6.2831853f * static_cast<float>(i / 32) / (points / 32.0f);
    const float r = 4.0f + ring * 1.5f + noise(rng);
    float v[5] = {r * std::cos(az), r * std::sin(az), -1.8f + 0.05f * ring + noise(rng),
                  static_cast<float>(rng() % 256), 0.1f * static_cast<float>(i) / static_cast<float>(points)};
    std::memcpy(c.data.data() + i * c.point_step, v, sizeof(v));
    uint16_t ring16 = static_cast<uint16_t>(ring);
    std::memcpy(c.data.data() + i * c.point_step + 20, &ring16, 2);
  }
  return encode(c);
}

std::vector<Encoded> make_messages(std::mt19937& rng) {
  std::vector<Encoded> out;
  auto add = [&](std::string topic, std::string type, double hz, auto make) {
    Encoded e{std::move(topic), std::move(type), hz, {}};
    for (int v = 0; v < 4; ++v) e.variants.push_back(make());
    out.push_back(std::move(e));
  };
  for (const char* side : {"front", "rear"}) {
    add(std::string("/sensors/lidar_") + side + "/points", "sensor_msgs/msg/PointCloud2", 10,
        [&] { return lidar_sweep(rng, 32 * 1024, side); });
    add(std::string("/sensors/camera_") + side + "/image/compressed", "sensor_msgs/msg/CompressedImage", 15, [&] {
      msg::CompressedImage m{header(side), "jpeg", std::vector<uint8_t>(120 * 1024)};
      for (auto& b : m.data) b = static_cast<uint8_t>(rng());  // JPEG bytes are close to random
      return encode(m);
    });
  }
  for (const char* imu : {"/sensors/imu_front", "/sensors/imu_rear", "/sensors/imu_cab"}) {
    add(imu, "sensor_msgs/msg/Imu", 100, [&] {
      msg::Imu m;
      m.header = header("imu");
      m.angular_velocity = {0.01 * (rng() % 100), 0.02, 0.03};
      m.linear_acceleration = {0.1, 0.2, 9.81};
      return encode(m);
    });
  }
  add("/vehicle/odom", "nav_msgs/msg/Odometry", 25, [&] {
    msg::Odometry m;
    m.header = header("odom");
    m.child_frame_id = "base_link";
    m.pose.pose.position = {1.0 * (rng() % 100), 2, 0};
    return encode(m);
  });
  add("/vehicle/joints", "sensor_msgs/msg/JointState", 25, [&] {
    msg::JointState m{header(""), {"articulation", "boom", "bucket"}, {0.1, 0.2, 0.3}, {0, 0, 0}, {}};
    return encode(m);
  });
  add("/vehicle/command", "sensvla_msgs/msg/LoaderCommand", 25, [&] {
    return encode(msg::LoaderCommand{header("base_link"), 1.5, 0.1 * (rng() % 10), 0.2, -0.1});
  });
  return out;
}

// Writes messages in time order until the file holds `target_bytes`.
// Returns the number of messages.
uint64_t write_recording(McapWriter& w, const std::vector<Encoded>& topics, uint64_t target_bytes) {
  std::vector<uint16_t> channels;
  for (const auto& t : topics) channels.push_back(add_ros2_channel(w, t.topic, t.type));
  w.write_metadata({"sensvla", {{"scenario", "loading"}, {"seed", "1"}, {"simulator", "bench"}}});
  const uint64_t tick = 10'000'000;  // 10 ms: the IMU period, every other rate divides it
  uint64_t count = 0;
  for (uint64_t k = 0; w.bytes_written() < target_bytes; ++k) {
    const uint64_t t = 1'000'000'000ull + k * tick;
    for (size_t i = 0; i < topics.size(); ++i) {
      const uint64_t every = static_cast<uint64_t>(100.0 / topics[i].rate_hz + 0.5);
      if (k % every != 0) continue;
      const auto& m = topics[i].variants[(k / every) % topics[i].variants.size()];
      w.write_message(channels[i], t, t, m.data(), m.size());
      ++count;
    }
  }
  return count;
}

// Forwards to a file sink and times the final commit (fsync + rename).
class TimedSink : public Sink {
 public:
  explicit TimedSink(const std::string& path) : inner_(file_sink(path)) {}
  void write(const void* data, size_t size) override { inner_->write(data, size); }
  void commit() override {
    Stopwatch w;
    inner_->commit();
    commit_seconds = w.seconds();
  }
  double commit_seconds = 0;

 private:
  std::unique_ptr<Sink> inner_;
};

// Decodes into one reused message per type, as a dataset loader would.
uint64_t decode_message(const MessageView& m) {
  static msg::PointCloud2 cloud;
  static msg::CompressedImage image;
  static msg::Imu imu;
  static msg::Odometry odom;
  static msg::JointState joints;
  static msg::LoaderCommand command;
  const std::string& type = m.schema->name;
  if (type == "sensor_msgs/msg/PointCloud2") return decode_into(m.data, m.size, &cloud), cloud.data.size();
  if (type == "sensor_msgs/msg/CompressedImage") return decode_into(m.data, m.size, &image), image.data.size();
  if (type == "sensor_msgs/msg/Imu") return decode_into(m.data, m.size, &imu), imu.header.frame_id.size();
  if (type == "nav_msgs/msg/Odometry") return decode_into(m.data, m.size, &odom), odom.child_frame_id.size();
  if (type == "sensor_msgs/msg/JointState") return decode_into(m.data, m.size, &joints), joints.name.size();
  if (type == "sensvla_msgs/msg/LoaderCommand") return decode_into(m.data, m.size, &command), command.header.frame_id.size();
  return 0;
}

struct WriteResult {
  double seconds = 0, commit_seconds = 0, bytes = 0;
  uint64_t messages = 0;
};

// Writes the recording with stored (uncompressed) chunks to `path`, timing
// the final fsync + rename separately; the file is removed afterwards.
WriteResult time_write(const std::string& path, const std::vector<Encoded>& topics, uint64_t target) {
  WriterOptions stored;
  stored.compression = Compression::None;
  auto sink = std::make_unique<TimedSink>(path);
  TimedSink* timed = sink.get();
  Stopwatch watch;
  McapWriter writer(std::move(sink), stored);
  WriteResult r;
  r.messages = write_recording(writer, topics, target);
  writer.close();
  r.seconds = watch.seconds();
  r.commit_seconds = timed->commit_seconds;
  r.bytes = static_cast<double>(std::filesystem::file_size(path));
  std::filesystem::remove(path);
  return r;
}

struct ReadResult {
  double seconds = 1e9;
  double cpu_seconds = 0;  // user + system time of the whole process (both threads)
  uint64_t messages = 0;
};

// CPU time of this process so far: on a shared machine wall time includes
// waiting for a core, CPU time does not.
double cpu_seconds() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return static_cast<double>(u.ru_utime.tv_sec + u.ru_stime.tv_sec) +
         1e-6 * static_cast<double>(u.ru_utime.tv_usec + u.ru_stime.tv_usec);
}

ReadResult time_read(const std::string& path, const std::string& topic, bool decode_all, int repeats) {
  ReadResult best;
  for (int r = 0; r < repeats; ++r) {
    Stopwatch watch;
    const double cpu0 = cpu_seconds();
    auto reader = McapReader::open(path);
    ReadOptions q;
    if (!decode_all) q.topics = {topic};
    uint64_t sink = 0;
    uint64_t n = reader->read_messages(q, [&](const MessageView& m) { sink += decode_all ? decode_message(m) : m.size; });
    double s = watch.seconds();
    const double cpu = cpu_seconds() - cpu0;
    if (!reader->problems().empty() || sink == 0) {
      std::fprintf(stderr, "bench_mcap: read failed (%zu problems)\n", reader->problems().size());
      std::exit(1);
    }
    if (s < best.seconds) best = {s, cpu, n};
  }
  return best;
}

}  // namespace

int main(int argc, char** argv) {
  int64_t size_mb = 512;
  int repeats = 3;
  std::string dir = std::filesystem::temp_directory_path().string();
  std::string topic = "/sensors/imu_front";
  bool json = false, with_node = true;
  std::string existing;
  bool keep = false;
  for (int i = 1; i < argc; ++i) {
    std::string a = argv[i];
    if (a == "--size-mb" && i + 1 < argc) size_mb = std::atoll(argv[++i]);
    else if (a == "--dir" && i + 1 < argc) dir = argv[++i];
    else if (a == "--repeats" && i + 1 < argc) repeats = std::atoi(argv[++i]);
    else if (a == "--topic" && i + 1 < argc) topic = argv[++i];
    else if (a == "--no-node") with_node = false;
    else if (a == "--json") json = true;
    else if (a == "--file" && i + 1 < argc) existing = argv[++i];
    else if (a == "--keep") keep = true;
    else {
      std::fprintf(stderr, "usage: bench_mcap [--size-mb N] [--dir DIR] [--repeats R] [--topic T] [--no-node] [--json] [--file F] [--keep]\n");
      return a == "--help" ? 0 : 2;
    }
  }
  const uint64_t target = static_cast<uint64_t>(size_mb) << 20;
  const std::string path = existing.empty() ? dir + "/sensvla-bench-" + std::to_string(getpid()) + ".mcap" : existing;
  const std::string stored_path = dir + "/sensvla-bench-" + std::to_string(getpid()) + "-stored.mcap";
  std::mt19937 rng(7);
  const auto topics = make_messages(rng);

  WriteResult write{};
  if (existing.empty()) {
    write = time_write(stored_path, topics, target);
    // The benchmark file, zstd-chunked (the writer's default).
    McapWriter w(path);
    write_recording(w, topics, target);
    w.close();
  }
  const double bytes = static_cast<double>(std::filesystem::file_size(path));
  time_read(path, topic, true, 1);  // warm the page cache for both readers
  const ReadResult topic_read = time_read(path, topic, false, repeats);
  const ReadResult full = time_read(path, topic, true, repeats);

  nlohmann::json node = nullptr;
  if (with_node) {
    std::string cmd = std::string("node ") + sensvla::build_paths::source_dir() + "/scripts/mcap/bench_read.cjs '" + path + "' '" + topic + "'";
    FILE* p = popen(cmd.c_str(), "r");
    std::string out;
    char buf[4096];
    size_t n;
    while (p && (n = fread(buf, 1, sizeof(buf), p)) > 0) out.append(buf, n);
    if (p && pclose(p) == 0) node = nlohmann::json::parse(out);
    else std::fprintf(stderr, "bench_mcap: node reference failed; is scripts/setup.sh done?\n");
  }
  if (existing.empty() && !keep) std::filesystem::remove(path);
  if (keep) std::fprintf(stderr, "bench_mcap: kept %s\n", path.c_str());

  const double mb = bytes / (1 << 20);
  nlohmann::json result = {
      {"file_mb", mb},
      {"messages", full.messages},
      {"write_uncompressed_mb_s", write.bytes / (1 << 20) / (write.seconds - write.commit_seconds)},
      {"write_uncompressed_with_fsync_mb_s", write.bytes / (1 << 20) / write.seconds},
      {"write_messages", write.messages},
      {"topic", topic},
      {"topic_messages", topic_read.messages},
      {"topic_read_s", topic_read.seconds},
      {"topic_read_mb_s", mb / topic_read.seconds},
      {"topic_read_cpu_s", topic_read.cpu_seconds},
      {"full_decode_s", full.seconds},
      {"full_decode_mb_s", mb / full.seconds},
      {"full_decode_cpu_s", full.cpu_seconds},
  };
  if (!node.is_null()) {
    result["node_topic_read_s"] = node["topic_seconds"];
    result["node_topic_read_cpu_s"] = node["topic_cpu_seconds"];
    result["node_full_decode_s"] = node["decode_seconds"];
    result["node_full_decode_cpu_s"] = node["decode_cpu_seconds"];
    result["topic_read_speedup"] = node["topic_seconds"].get<double>() / topic_read.seconds;
    result["full_decode_speedup"] = node["decode_seconds"].get<double>() / full.seconds;
    // On a shared machine CPU time is the steadier comparison.
    result["topic_read_cpu_speedup"] = node["topic_cpu_seconds"].get<double>() / topic_read.cpu_seconds;
    result["full_decode_cpu_speedup"] = node["decode_cpu_seconds"].get<double>() / full.cpu_seconds;
    if (node["topic_messages"] != topic_read.messages || node["decode_messages"] != full.messages) {
      std::fprintf(stderr, "bench_mcap: node read a different number of messages\n");
      return 1;
    }
  }
  if (json) {
    std::printf("%s\n", result.dump(2).c_str());
    return 0;
  }
  std::printf("file: %.0f MB zstd, %llu messages\n", mb, static_cast<unsigned long long>(full.messages));
  std::printf("write uncompressed: %.0f MB/s (%.0f MB/s including the final fsync; target >= 300)\n",
              result["write_uncompressed_mb_s"].get<double>(), result["write_uncompressed_with_fsync_mb_s"].get<double>());
  std::printf("indexed read of %s: %.3f s, %.3f s CPU (%llu messages)\n", topic.c_str(), topic_read.seconds,
              topic_read.cpu_seconds, static_cast<unsigned long long>(topic_read.messages));
  std::printf("full decode: %.3f s, %.0f MB/s (%.3f s CPU)\n", full.seconds, mb / full.seconds, full.cpu_seconds);
  if (!node.is_null()) {
    std::printf("@mcap/core topic read: %.3f s, %.3f s CPU -> %.1fx wall, %.1fx CPU\n",
                node["topic_seconds"].get<double>(), node["topic_cpu_seconds"].get<double>(),
                result["topic_read_speedup"].get<double>(), result["topic_read_cpu_speedup"].get<double>());
    std::printf("@mcap/core full decode: %.3f s, %.3f s CPU -> %.1fx wall, %.1fx CPU (target >= 5x)\n",
                node["decode_seconds"].get<double>(), node["decode_cpu_seconds"].get<double>(),
                result["full_decode_speedup"].get<double>(), result["full_decode_cpu_speedup"].get<double>());
  }
  return 0;
}
