// Benchmark: the DDS layer over loopback (docs/dds.md).
//
// 1. One-way latency, write() to the reader's callback, per message size
//    class, on each loopback transport (UDPv4 on 127.0.0.1; and with Fast
//    DDS shared memory): a writer participant and a reader participant in
//    this process, intra-process delivery off, so every sample crosses the
//    transport as another process's would. Sizes: a LoaderCommand (~70 B),
//    an IMU sample (324 B), a camera JPEG (64 KiB), a lidar sweep of the
//    paper preset (65,536 points, 1.5 MiB, 25 UDP fragments). Each class
//    sends N samples at its SPEC rate (or 100 Hz) and reports p50/p99/max.
//    The reference is the same round trip through the kernel alone: a
//    UDP datagram of the same size (up to 64 KiB) to a socket on 127.0.0.1.
//
// 2. `bridge --mcap` throughput against the recording's real-time rate: a
//    synthetic 10 s recording at SPEC §2 rates and paper-preset sizes (two
//    1.5 MB lidars at 10 Hz, two 60 KB JPEG cameras at 15 Hz, three IMUs at
//    100 Hz, odometry and joints at 25 Hz, 1 Hz camera info) is played with
//    --rate 0 (as fast as possible) to an in-process recorder-style reader
//    on every topic; reported: messages/s and MB/s published, the fraction
//    received, and the recording's own real-time rate. Then at --rate 1 for
//    the lateness behind schedule.
//
//   bench_dds [--samples N] [--seconds S] [--json]
#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <map>
#include <memory>
#include <mutex>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>

#include "dds/participant.h"
#include "dds/player.h"
#include "io/mcap_writer.h"
#include "io/pointcloud.h"
#include "io/ros_messages.h"

namespace {

using namespace sensvla;
using namespace sensvla::dds;
using Clock = std::chrono::steady_clock;

int64_t now_ns() { return std::chrono::duration_cast<std::chrono::nanoseconds>(Clock::now().time_since_epoch()).count(); }

struct Stats {
  double p50 = 0, p99 = 0, max = 0;
  size_t n = 0;
};

Stats stats(std::vector<double> v) {
  Stats s;
  s.n = v.size();
  if (v.empty()) return s;
  std::sort(v.begin(), v.end());
  auto rank = [&](double q) { return v[std::min(v.size() - 1, static_cast<size_t>(std::ceil(q * v.size())) - 1)]; };
  s.p50 = rank(0.5), s.p99 = rank(0.99), s.max = v.back();
  return s;
}

struct SizeClass {
  const char* name;
  std::string topic;
  size_t bytes;  // approximate payload size
  double hz;
};

// A payload of the class: a message of the topic's type whose header stamp
// carries the sample's index (so the reader knows which write it is).
std::vector<uint8_t> payload(const SizeClass& c, uint32_t index, std::mt19937& rng) {
  io::msg::Header h;
  h.stamp = {0, index};
  h.frame_id = "bench";
  if (c.topic == "/vehicle/command") {
    io::msg::LoaderCommand m;
    m.header = h;
    m.vx = 1.0;
    return io::encode(m);
  }
  if (c.topic == "/sensors/imu_cab") {
    io::msg::Imu m;
    m.header = h;
    return io::encode(m);
  }
  if (c.topic == "/sensors/camera_front/image/compressed") {
    io::msg::CompressedImage m;
    m.header = h;
    m.format = "jpeg";
    m.data.resize(c.bytes);
    for (auto& b : m.data) b = static_cast<uint8_t>(rng());
    return io::encode(m);
  }
  io::msg::PointCloud2 m = io::make_point_cloud({{"x"}, {"y"}, {"z"}, {"intensity"}, {"t"}, {"ring", io::msg::PointField::UINT16}},
                                                65'536, 1, true);
  m.header = h;
  for (auto& b : m.data) b = static_cast<uint8_t>(rng());
  return io::encode(m);
}

// write() -> callback, `samples` samples of one class on one transport.
Stats dds_latency(Transport transport, int domain, const SizeClass& c, int samples, size_t* bytes_out) {
  ParticipantOptions o;
  o.domain = domain;
  o.transport = transport;
  Participant pub(o), sub(o);
  const TopicSpec spec = topic_spec(c.topic);
  std::vector<int64_t> sent(samples, 0), got(samples, 0);
  std::atomic<int> received{0};
  Reader reader = sub.create_reader(spec, [&](const Sample& s) {
    const int64_t t = now_ns();
    uint32_t index = 0;
    std::memcpy(&index, s.data + 8, 4);  // header.stamp.nanosec, little endian
    if (index < got.size() && got[index] == 0) {
      got[index] = t;
      ++received;
    }
  });
  Writer writer = pub.create_writer(spec);
  writer.wait_for_readers(1, 10'000'000'000);
  reader.wait_for_writers(1, 10'000'000'000);
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  std::mt19937 rng(1);
  std::vector<std::vector<uint8_t>> payloads;
  for (int i = 0; i < std::min(samples, 4); ++i) payloads.push_back(payload(c, 0, rng));
  *bytes_out = payloads[0].size();
  const auto period = std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(1.0 / c.hz));
  auto next = Clock::now();
  for (int i = 0; i < samples; ++i) {
    auto& p = payloads[i % payloads.size()];
    std::memcpy(p.data() + 8, &i, 4);
    sent[i] = now_ns();
    (void)writer.write(p);
    next += period;
    std::this_thread::sleep_until(next);
  }
  const auto until = Clock::now() + std::chrono::seconds(2);
  while (received < samples && Clock::now() < until) std::this_thread::sleep_for(std::chrono::milliseconds(5));
  std::vector<double> lat;
  for (int i = 0; i < samples; ++i) {
    if (got[i]) lat.push_back((got[i] - sent[i]) * 1e-3);  // us
  }
  return stats(lat);
}

// The kernel alone: one UDP datagram of `bytes` (<= 64 KiB) to a socket on
// 127.0.0.1, timed from sendto() to recv() returning on another thread.
Stats udp_latency(size_t bytes, int samples, double hz) {
  bytes = std::min<size_t>(bytes, 65'000);
  int rx = socket(AF_INET, SOCK_DGRAM, 0), tx = socket(AF_INET, SOCK_DGRAM, 0);
  int size = 4 << 20;
  setsockopt(rx, SOL_SOCKET, SO_RCVBUF, &size, sizeof(size));
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  addr.sin_port = 0;
  bind(rx, reinterpret_cast<sockaddr*>(&addr), sizeof(addr));
  socklen_t len = sizeof(addr);
  getsockname(rx, reinterpret_cast<sockaddr*>(&addr), &len);
  std::vector<int64_t> sent(samples), got(samples, 0);
  std::thread receiver([&] {
    std::vector<uint8_t> buf(bytes + 16);
    for (int i = 0; i < samples; ++i) {
      if (recv(rx, buf.data(), buf.size(), 0) < 4) break;
      int index = 0;
      std::memcpy(&index, buf.data(), 4);
      if (index >= 0 && index < samples) got[index] = now_ns();
    }
  });
  std::vector<uint8_t> msg(bytes, 7);
  const auto period = std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(1.0 / hz));
  auto next = Clock::now();
  for (int i = 0; i < samples; ++i) {
    std::memcpy(msg.data(), &i, 4);
    sent[i] = now_ns();
    sendto(tx, msg.data(), msg.size(), 0, reinterpret_cast<sockaddr*>(&addr), sizeof(addr));
    next += period;
    std::this_thread::sleep_until(next);
  }
  shutdown(rx, SHUT_RDWR);
  receiver.join();
  close(rx);
  close(tx);
  std::vector<double> lat;
  for (int i = 0; i < samples; ++i) {
    if (got[i]) lat.push_back((got[i] - sent[i]) * 1e-3);
  }
  return stats(lat);
}

// A synthetic recording at SPEC §2 rates with paper-preset sizes.
std::string write_recording(const std::string& path, double seconds) {
  io::McapWriter w(path);
  std::mt19937 rng(3);
  struct Stream {
    std::string topic;
    double hz;
    std::vector<uint8_t> cdr;
    uint16_t channel = 0;
  };
  std::vector<Stream> streams;
  auto cloud = [&] {
    io::msg::PointCloud2 m = io::make_point_cloud(
        {{"x"}, {"y"}, {"z"}, {"intensity"}, {"t"}, {"ring", io::msg::PointField::UINT16}}, 65'536, 1, true);
    for (auto& b : m.data) b = static_cast<uint8_t>(rng());
    return io::encode(m);
  };
  auto jpeg = [&] {
    io::msg::CompressedImage m;
    m.format = "jpeg";
    m.data.resize(60'000);
    for (auto& b : m.data) b = static_cast<uint8_t>(rng());
    return io::encode(m);
  };
  streams.push_back({"/sensors/lidar_front/points", 10, cloud()});
  streams.push_back({"/sensors/lidar_rear/points", 10, cloud()});
  streams.push_back({"/sensors/camera_front/image/compressed", 15, jpeg()});
  streams.push_back({"/sensors/camera_rear/image/compressed", 15, jpeg()});
  for (const char* imu : {"/sensors/imu_front", "/sensors/imu_rear", "/sensors/imu_cab"}) {
    streams.push_back({imu, 100, io::encode(io::msg::Imu{})});
  }
  streams.push_back({"/vehicle/odom", 25, io::encode(io::msg::Odometry{})});
  io::msg::JointState j;
  j.name = {"articulation", "boom", "bucket"};
  j.position = {0, 0, 0};
  streams.push_back({"/vehicle/joints", 25, io::encode(j)});
  streams.push_back({"/sensors/camera_front/camera_info", 1, io::encode(io::msg::CameraInfo{})});
  std::map<std::string, std::string> types;
  for (auto& s : streams) s.channel = io::add_ros2_channel(w, s.topic, topic_spec(s.topic).type);
  struct Event {
    uint64_t t;
    size_t stream;
  };
  std::vector<Event> events;
  for (size_t i = 0; i < streams.size(); ++i) {
    for (double t = 0; t < seconds; t += 1.0 / streams[i].hz) events.push_back({static_cast<uint64_t>(t * 1e9) + 1'000'000'000, i});
  }
  std::sort(events.begin(), events.end(), [](const Event& a, const Event& b) { return a.t < b.t; });
  for (const auto& e : events) {
    const auto& s = streams[e.stream];
    w.write_message(s.channel, e.t, e.t, s.cdr.data(), s.cdr.size());
  }
  w.close();
  return path;
}

nlohmann::json bridge_run(const std::string& mcap, double rate, int domain) {
  ParticipantOptions o;
  o.domain = domain;
  o.transport = Transport::Loopback;
  Participant sub(o);
  std::atomic<uint64_t> messages{0}, bytes{0};
  std::vector<Reader> readers;
  std::vector<std::unique_ptr<std::atomic<uint64_t>>> per_topic;
  for (const char* topic : {"/sensors/lidar_front/points", "/sensors/lidar_rear/points",
                            "/sensors/camera_front/image/compressed", "/sensors/camera_rear/image/compressed",
                            "/sensors/imu_front", "/sensors/imu_rear", "/sensors/imu_cab", "/vehicle/odom",
                            "/vehicle/joints", "/sensors/camera_front/camera_info"}) {
    ReaderOptions ro;
    ro.depth = 64;
    per_topic.push_back(std::make_unique<std::atomic<uint64_t>>(0));
    std::atomic<uint64_t>* count = per_topic.back().get();
    readers.push_back(sub.create_reader(topic_spec(topic), [&messages, &bytes, count](const Sample& s) {
      ++messages;
      ++*count;
      bytes += s.size;
    }, ro));
  }
  PlayerOptions po;
  po.mcap = mcap;
  po.rate = rate;
  po.participant = o;
  po.wait_for_subscribers = 1;
  const PlayerReport r = play_recording(po);
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  nlohmann::json j = to_json(r);
  // Per topic: published and received, where they differ.
  nlohmann::json losses = nlohmann::json::object();
  for (size_t i = 0; i < readers.size(); ++i) {
    for (const auto& t : r.topics) {
      if (t.topic == readers[i].spec().topic && t.messages != per_topic[i]->load()) {
        losses[t.topic] = {{"published", t.messages}, {"received", per_topic[i]->load()}, {"lost", readers[i].stats().lost}};
      }
    }
  }
  j.erase("topics");
  j["losses"] = losses;
  j["received_messages"] = messages.load();
  j["received_fraction"] = r.messages ? static_cast<double>(messages.load()) / r.messages : 0;
  j["received_mb"] = bytes.load() / 1e6;
  return j;
}

double load_average() {
  double l[1] = {0};
  return getloadavg(l, 1) == 1 ? l[0] : -1;
}

}  // namespace

int main(int argc, char** argv) {
  int samples = 500;
  double seconds = 10;
  bool json_out = false;
  for (int i = 1; i < argc; ++i) {
    if (!std::strcmp(argv[i], "--samples") && i + 1 < argc) samples = std::atoi(argv[++i]);
    else if (!std::strcmp(argv[i], "--seconds") && i + 1 < argc) seconds = std::atof(argv[++i]);
    else if (!std::strcmp(argv[i], "--json")) json_out = true;
    else {
      std::fprintf(stderr, "usage: bench_dds [--samples N] [--seconds S] [--json]\n");
      return 2;
    }
  }
  set_intraprocess_delivery(false);
  const std::vector<SizeClass> classes = {
      {"command", "/vehicle/command", 0, 25},
      {"imu", "/sensors/imu_cab", 0, 100},
      {"jpeg_64k", "/sensors/camera_front/image/compressed", 64 * 1024, 15},
      {"lidar_1.5m", "/sensors/lidar_front/points", 0, 10},
  };
  nlohmann::json doc = {{"load_average", load_average()}, {"latency_us", nlohmann::json::array()}};
  int domain = 220;
  if (!json_out) std::printf("one-way latency, write() to callback, us (p50 / p99 / max, received of sent)\n");
  for (const auto& c : classes) {
    const int n = c.hz <= 10 ? std::max(20, samples / 5) : samples;
    for (Transport t : {Transport::Loopback, Transport::LoopbackShm}) {
      size_t bytes = 0;
      const Stats s = dds_latency(t, domain++, c, n, &bytes);
      const Stats k = udp_latency(bytes, n, c.hz);
      doc["latency_us"].push_back({{"class", c.name}, {"bytes", bytes}, {"transport", transport_name(t)},
                                   {"samples", n}, {"received", s.n}, {"p50", s.p50}, {"p99", s.p99},
                                   {"max", s.max}, {"udp_reference", {{"p50", k.p50}, {"p99", k.p99}, {"bytes", std::min<size_t>(bytes, 65'000)}}}});
      if (!json_out) {
        std::printf("  %-10s %8zu B  %-12s %8.1f / %8.1f / %8.1f  (%zu of %d)   kernel UDP %zu B: %.1f / %.1f\n", c.name,
                    bytes, transport_name(t), s.p50, s.p99, s.max, s.n, n, std::min<size_t>(bytes, 65'000), k.p50,
                    k.p99);
      }
    }
  }
  const std::string mcap = "/tmp/bench_dds_" + std::to_string(getpid()) + ".mcap";
  write_recording(mcap, seconds);
  const nlohmann::json fast = bridge_run(mcap, 0, domain++);
  const nlohmann::json paced = bridge_run(mcap, 1, domain++);
  std::remove(mcap.c_str());
  doc["bridge_rate0"] = fast;
  doc["bridge_rate1"] = paced;
  if (json_out) {
    std::printf("%s\n", doc.dump(2).c_str());
    return 0;
  }
  std::printf("bridge --mcap (%.0f s synthetic recording, paper sizes): the recording's real-time rate %.0f msg/s, %.1f MB/s\n",
              seconds, fast["recording_messages_per_s"].get<double>(), fast["recording_mb_per_s"].get<double>());
  std::printf("  --rate 0: %.0f msg/s, %.1f MB/s published = %.1fx real time; %.1f %% of the messages received\n",
              fast["messages_per_s"].get<double>(), fast["mb_per_s"].get<double>(), fast["realtime_factor"].get<double>(),
              100 * fast["received_fraction"].get<double>());
  std::printf("  --rate 1: %.2fx real time, lateness p50 %.2f ms, p99 %.2f ms, max %.2f ms; %.1f %% received\n",
              paced["realtime_factor"].get<double>(), paced["lateness_ms"]["p50"].get<double>(),
              paced["lateness_ms"]["p99"].get<double>(), paced["lateness_ms"]["max"].get<double>(),
              100 * paced["received_fraction"].get<double>());
  for (const auto* run : {&fast, &paced}) {
    for (const auto& [topic, l] : (*run)["losses"].items()) {
      std::printf("  %s %s: %llu of %llu received\n", run == &fast ? "--rate 0" : "--rate 1", topic.c_str(),
                  static_cast<unsigned long long>(l["received"].get<uint64_t>()),
                  static_cast<unsigned long long>(l["published"].get<uint64_t>()));
    }
  }
  std::printf("load average %.2f\n", doc["load_average"].get<double>());
  return 0;
}
