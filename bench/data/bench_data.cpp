// Benchmark: the dataset pipeline against what the `tiny` training step
// consumes (issue 7: the loader must deliver >= 3x that).
//
// Data: by default demo-preset recordings simulated here (`sensvla simulate
// --preset demo`, the simulator library), or --data DIR, or --synthetic
// recordings written here with the demo preset's shapes (two 16 x 512
// lidars at 10 Hz, two 128 x 96 JPEG cameras at 15 Hz, three IMUs at 100 Hz,
// odometry/joints/commands at 25 Hz).
//
// Prints: index time per recording, built and from the cache; loader
// samples per second with 1 and 2 worker threads for both models' inputs
// (sensvla: both cameras decoded, lidar accumulated over 0.5 s with
// per-point ego-motion compensation; baseline: no lidar), each normalised
// and collated into tensors of the tiny batch size, shuffled, with the
// chunk cache and without it (the loader before the cache); time per
// sample by stage (read = MCAP read + decompression + CDR decode, decode =
// JPEG, lidar = compensation, collate = tensors); the bare reader over
// each sample's time range as a reference; then a few real tiny training
// steps of each model (train_consumption.h) and the ratio loader / training
// with "target >= 3x: met / not met".
//
//   bench_data [--data DIR | --synthetic] [--sequences N] [--seconds S] [--keep]
//              [--batches B] [--train-steps N] [--no-train] [--tokenizer FILE] [--json]
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <map>
#include <sys/resource.h>
#include <unistd.h>
#include <random>
#include <string>
#include <tuple>

#include <nlohmann/json.hpp>

#include "core/error.h"
#include "core/timer.h"
#include "data/assembler.h"
#include "data/dataset.h"
#include "data/live_recording.h"
#include "data/loader.h"
#include "io/image_codec.h"
#include "io/mcap_reader.h"
#include "io/mcap_writer.h"
#include "io/pointcloud.h"
#include "io/ros_messages.h"
#include "sim/simulator.h"
#include "train_consumption.h"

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

// User + system CPU time of the whole process so far.
double process_cpu_seconds() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return static_cast<double>(u.ru_utime.tv_sec + u.ru_stime.tv_sec) +
         1e-6 * static_cast<double>(u.ru_utime.tv_usec + u.ru_stime.tv_usec);
}

struct LoaderRun {
  double samples_per_s = 0;
  // CPU time per sample over all threads: when 2 workers do not run twice
  // as fast but cost the same CPU per sample, the cores were not there
  // (other load), not contended inside the loader.
  double cpu_ms_per_sample = 0;
  data::StageTimes times;
  io::ChunkCache::Stats cache;
  int64_t samples = 0;
};

// `batches` batches of the tiny config's size (8), shuffled as training
// draws them; with_lidar false is what the baseline model loads.
LoaderRun run_loader(const data::Dataset& d, std::shared_ptr<const NormStats> stats, int workers, int batches,
                     bool with_lidar, uint64_t cache_bytes) {
  data::LoaderOptions o;
  o.batch_size = 8;
  o.workers = workers;
  o.prefetch = 4;
  o.with_lidar = with_lidar;
  o.chunk_cache_bytes = cache_bytes;
  data::Loader loader(d, stats, o);
  const double cpu0 = process_cpu_seconds();
  Stopwatch watch;
  LoaderRun r;
  for (int b = 0; b < batches; ++b) {
    auto batch = loader.next();
    if (!batch) break;
    r.samples += batch->size();
  }
  r.samples_per_s = static_cast<double>(r.samples) / watch.seconds();
  r.cpu_ms_per_sample = 1e3 * (process_cpu_seconds() - cpu0) / static_cast<double>(std::max<int64_t>(1, r.samples));
  r.times = loader.times();
  r.cache = loader.chunk_cache_stats();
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

// Live against file assembly (issue 31): one training sequence's messages
// replayed in log-time order into a data::LiveRecording up to each kept
// tick + 200 ms (pruned behind it), then the same ticks assembled from the
// live store and from the file (no chunk cache: one covering read each).
// Seconds per tick: {live, file}; the replay itself is not timed.
std::pair<double, double> live_vs_file_per_tick(const data::Dataset& d, int ticks) {
  const auto train = d.samples(data::Split::Train);
  const int sequence = train.front().sequence;
  const auto recording = d.recording(sequence);
  std::vector<int64_t> kept;
  for (const auto& s : train)
    if (s.sequence == sequence) kept.push_back(s.t0);
  std::sort(kept.begin(), kept.end());
  std::vector<std::tuple<std::string, uint64_t, std::shared_ptr<const std::vector<uint8_t>>>> messages;
  McapReader::open(recording->path)->read_messages({}, [&](const MessageView& m) {
    messages.emplace_back(m.channel->topic, m.log_time, std::make_shared<const std::vector<uint8_t>>(m.data, m.data + m.size));
  });
  const DataConfig config = d.options().config;
  data::LiveRecording live(recording->name, recording->task_group);
  data::SampleAssembler from_live(live.shared_recording(), config, live.message_source());
  data::SampleAssembler from_file(recording, config);
  data::Sample sample;
  double live_s = 0, file_s = 0;
  size_t next = 0;
  int n = 0;
  for (size_t k = 0; k < kept.size() && n < ticks; k += std::max<size_t>(1, kept.size() / ticks), ++n) {
    for (; next < messages.size() && std::get<1>(messages[next]) <= static_cast<uint64_t>(kept[k]) + 200'000'000; ++next)
      live.add(std::get<0>(messages[next]), std::get<1>(messages[next]), std::get<2>(messages[next]));
    live.prune(data::LiveRecording::horizon(config, kept[k]));
    Stopwatch w;
    from_live.assemble(kept[k], &sample, true, nullptr, false);
    live_s += w.seconds();
    w = Stopwatch();
    from_file.assemble(kept[k], &sample, true, nullptr, false);
    file_s += w.seconds();
  }
  return {live_s / std::max(1, n), file_s / std::max(1, n)};
}

struct Args {
  std::string dir;
  bool synthetic = false, keep = false, train = true, json = false;
  int sequences = 4, batches = 120, train_steps = 10;
  double seconds = 20;
  std::string tokenizer;
};

Args parse_args(int argc, char** argv) {
  Args a;
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    auto value = [&]() -> std::string {
      if (i + 1 >= argc) throw_bad_input(arg + ": expected a value");
      return argv[++i];
    };
    auto number = [&](double lo) {
      const std::string v = value();
      size_t used = 0;
      double x = 0;
      try {
        x = std::stod(v, &used);
      } catch (const std::exception&) {
        used = 0;
      }
      if (used != v.size() || !(x >= lo)) throw_bad_input(arg + ": '" + v + "' is not a number >= " + std::to_string(static_cast<int>(lo)));
      return x;
    };
    if (arg == "--data") a.dir = value();
    else if (arg == "--synthetic") a.synthetic = true;
    else if (arg == "--sequences") a.sequences = static_cast<int>(number(1));
    else if (arg == "--seconds") a.seconds = number(4);
    else if (arg == "--keep") a.keep = true;
    else if (arg == "--batches") a.batches = static_cast<int>(number(1));
    else if (arg == "--train-steps") a.train_steps = static_cast<int>(number(3));
    else if (arg == "--no-train") a.train = false;
    else if (arg == "--tokenizer") a.tokenizer = value();
    else if (arg == "--json") a.json = true;
    else throw_bad_input("unknown argument '" + arg + "' (usage: bench_data [--data DIR | --synthetic] [--sequences N] "
                         "[--seconds S] [--keep] [--batches B] [--train-steps N] [--no-train] [--tokenizer FILE] [--json])");
  }
  if (!a.dir.empty() && a.synthetic) throw_bad_input("--data and --synthetic exclude each other");
  return a;
}

// Demo-preset sequences from the simulator (mixed scenarios, the preset's
// faults), as `sensvla simulate --preset demo` writes them.
void simulate_demo(const std::string& dir, int sequences, double seconds) {
  sim::SimOptions so;
  so.duration_s = seconds;
  sim::validate(so);
  sim::simulate_dataset(so, dir, sequences, 2);
}

nlohmann::json loader_json(const LoaderRun& r) {
  const double per = 1e3 / static_cast<double>(std::max<int64_t>(1, r.times.samples));
  const auto& t = r.times;
  const uint64_t lookups = r.cache.hits + r.cache.misses;
  return {{"samples_per_s", r.samples_per_s},
          {"cpu_ms_per_sample", r.cpu_ms_per_sample},
          {"ms_per_sample",
           {{"read", t.read_s * per}, {"decode", t.decode_s * per}, {"lidar", t.lidar_s * per},
            {"lowdim", t.lowdim_s * per}, {"transforms", t.transform_s * per}, {"collate", t.collate_s * per}}},
          {"chunk_cache", {{"hits", r.cache.hits}, {"misses", r.cache.misses},
                           {"hit_rate", lookups ? static_cast<double>(r.cache.hits) / static_cast<double>(lookups) : 0.0},
                           {"bytes", r.cache.bytes}}}};
}

void print_loader(const char* what, const LoaderRun& r) {
  const double per = 1e3 / static_cast<double>(std::max<int64_t>(1, r.times.samples));
  const auto& t = r.times;
  const uint64_t lookups = r.cache.hits + r.cache.misses;
  std::printf("    %-30s %7.1f samples/s, CPU %.2f ms/sample | per sample: read %.2f ms, jpeg %.2f ms, lidar %.2f ms,"
              " lowdim %.3f ms, transforms %.3f ms, collate %.2f ms",
              what, r.samples_per_s, r.cpu_ms_per_sample, t.read_s * per, t.decode_s * per, t.lidar_s * per, t.lowdim_s * per,
              t.transform_s * per, t.collate_s * per);
  if (lookups) std::printf(" | cache hits %.0f%%", 100.0 * static_cast<double>(r.cache.hits) / static_cast<double>(lookups));
  std::printf("\n");
}

int run(const Args& a, const std::string& dir, const std::string& scratch) {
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
  if (built.samples(data::Split::Train).empty()) throw_bad_input(dir + ": no usable samples");
  const auto stats = std::make_shared<const NormStats>(built.compute_stats());
  const size_t n_seq = built.sequences().size();
  // Every recording's time series in memory first, so no timed run pays the load.
  w = Stopwatch();
  for (size_t i = 0; i < n_seq; ++i) cached.recording(static_cast<int>(i));
  const double load_s = w.seconds();

  const uint64_t cache_bytes = data::LoaderOptions{}.chunk_cache_bytes;
  struct Mode {
    const char* model;
    bool lidar;
  };
  const Mode modes[] = {{"sensvla", true}, {"baseline", false}};
  nlohmann::json loader = nlohmann::json::object();
  std::vector<std::pair<std::string, LoaderRun>> runs;  // (label, run), in the order printed
  std::map<std::string, double> best;                   // model -> 2-worker rate with the cache
  for (const Mode& m : modes) {
    for (int workers : {1, 2}) {
      for (bool with_cache : {true, false}) {
        const LoaderRun r = run_loader(cached, stats, workers, a.batches, m.lidar, with_cache ? cache_bytes : 0);
        const std::string suffix = with_cache ? "" : "/no_cache";
        loader[std::string(m.model) + "/workers_" + std::to_string(workers) + suffix] = loader_json(r);
        runs.emplace_back(std::string(m.model) + ", " + std::to_string(workers) + " worker" + (workers > 1 ? "s" : "") +
                              (with_cache ? "" : ", no cache"),
                          r);
        if (workers == 2 && with_cache) best[m.model] = r.samples_per_s;
      }
    }
  }
  const double bare = bare_read_per_sample(built, 64);
  const auto [live_tick, file_tick] = live_vs_file_per_tick(cached, 64);

  nlohmann::json j = {
      {"data", a.synthetic ? "synthetic demo-preset-shaped recordings" : a.dir.empty() ? "simulated demo preset" : dir},
      {"sequences", n_seq},
      {"samples", built.report()["samples"]},
      {"index_s_per_recording", index_s / static_cast<double>(n_seq)},
      {"index_cached_s_per_recording", cached_s / static_cast<double>(n_seq)},
      {"recording_load_s_per_recording", load_s / static_cast<double>(n_seq)},
      {"batch_size", 8},
      {"batches_per_run", a.batches},
      {"chunk_cache_bytes", cache_bytes},
      {"loader", loader},
      {"reference_bare_read_ms_per_sample", bare * 1e3},
      {"assemble_ms_per_tick", {{"live", live_tick * 1e3}, {"file", file_tick * 1e3}}},
  };
  if (!a.json) {
    std::printf("dataset pipeline on %s: %zu sequences, %lld samples\n", j["data"].get<std::string>().c_str(), n_seq,
                static_cast<long long>(j["samples"]["train"].get<int64_t>()));
    std::printf("  index: %.3f s per recording built, %.4f s from the cache; recording load %.3f s per recording\n",
                index_s / static_cast<double>(n_seq), cached_s / static_cast<double>(n_seq),
                load_s / static_cast<double>(n_seq));
    std::printf("  loader (%d shuffled batches of 8 per run; chunk cache %llu MiB):\n", a.batches,
                static_cast<unsigned long long>(cache_bytes >> 20));
    for (const auto& [label, r] : runs) print_loader(label.c_str(), r);
    std::printf("  reference, bare MCAP read + CDR decode of each sample's range: %.2f ms per sample\n", bare * 1e3);
    std::printf("  assemble per tick, sensvla inputs without the chunk: live store %.2f ms, file (no chunk cache) %.2f ms\n",
                live_tick * 1e3, file_tick * 1e3);
  }
  if (a.train) {
    const auto rates = bench::measure_tiny_training(dir, scratch, a.tokenizer, a.train_steps, 2);
    nlohmann::json tj = nlohmann::json::object();
    if (!a.json) std::printf("  tiny training step (train::train, %d steps, median after 2 warm-up steps):\n", a.train_steps);
    for (const auto& r : rates) {
      const double ratio = best.at(r.model) / std::max(r.samples_per_s, 1e-9);
      const bool met = ratio >= 3.0;
      tj[r.model] = {{"samples_per_s", r.samples_per_s}, {"step_samples_per_s", r.step_rates},
                     {"run_s", r.run_seconds},           {"loader_samples_per_s_2_workers", best.at(r.model)},
                     {"ratio", ratio},                   {"target_3x_met", met}};
      if (!a.json)
        std::printf("    %-8s consumes %.1f samples/s; loader (2 workers) %.1f -> %.2fx; target >= 3x: %s\n",
                    r.model.c_str(), r.samples_per_s, best.at(r.model), ratio, met ? "met" : "not met");
    }
    j["training"] = tj;
  }
  if (a.json) std::printf("%s\n", j.dump(2).c_str());
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  std::string dir, scratch;
  bool remove_data = false;
  int rc = 0;
  try {
    const Args a = parse_args(argc, argv);
    scratch = (std::filesystem::temp_directory_path() / ("sensvla-bench-data-" + std::to_string(getpid()))).string();
    std::filesystem::create_directories(scratch);
    dir = a.dir;
    if (dir.empty()) {
      dir = scratch + "/recordings";
      std::filesystem::create_directories(dir);
      remove_data = !a.keep;
      if (a.synthetic) {
        for (int s = 0; s < a.sequences; ++s) write_recording(dir + "/seq_" + std::to_string(s) + ".mcap", a.seconds, s);
      } else {
        simulate_demo(dir, a.sequences, a.seconds);
      }
      if (a.keep) std::fprintf(stderr, "bench_data: recordings kept in %s\n", dir.c_str());
    }
    rc = run(a, dir, scratch + "/work");
  } catch (const Error& e) {
    std::fprintf(stderr, "bench_data: %s\n", e.what());
    rc = e.exit_code();
  } catch (const std::exception& e) {
    std::fprintf(stderr, "bench_data: %s\n", e.what());
    rc = 2;
  }
  if (!scratch.empty()) {
    std::error_code ec;
    std::filesystem::remove_all(scratch + "/work", ec);
    if (remove_data) std::filesystem::remove_all(scratch, ec);
    else if (std::filesystem::is_empty(scratch, ec)) std::filesystem::remove(scratch, ec);
  }
  return rc;
}
