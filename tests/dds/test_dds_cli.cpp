// `sensvla bridge --mcap` and `sensvla record` as a user runs them, over the
// loopback wire on domains of their own:
//  - a simulated recording published by bridge and recorded by record gives
//    the same messages: every topic, every payload byte, in order, with log
//    times whose offsets match the original's within a bound;
//  - record ends cleanly on SIGINT/SIGTERM with a valid file;
//  - bridge --loop --restamp puts stamps on the wall clock, continuing
//    across the loop seam, and --rate scales the timing;
//  - bad input is a one-line error with exit status 2.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <mutex>

#include <nlohmann/json.hpp>

#include "dds/participant.h"
#include "dds_test_util.h"
#include "io/mcap_reader.h"
#include "io/mcap_writer.h"
#include "test_util.h"

namespace sensvla::dds {
namespace {

using namespace testing;
using nlohmann::json;
using sensvla::testing::read_bytes;
using sensvla::testing::run;
using sensvla::testing::sensvla_binary;
using sensvla::testing::TempDir;

struct Recorded {
  std::map<std::string, std::vector<std::vector<uint8_t>>> payloads;  // by topic, in log-time order
  std::map<std::string, std::vector<uint64_t>> log_times;
  std::map<std::string, std::string> types;
  size_t messages = 0;
};

Recorded read_recording(const std::string& path) {
  Recorded out;
  auto reader = io::McapReader::open(path);
  reader->read_messages({}, [&](const io::MessageView& m) {
    out.payloads[m.channel->topic].emplace_back(m.data, m.data + m.size);
    out.log_times[m.channel->topic].push_back(m.log_time);
    if (m.schema) out.types[m.channel->topic] = m.schema->name;
    ++out.messages;
  });
  EXPECT_TRUE(reader->problems().empty()) << path << ": " << reader->problems().front().message;
  return out;
}

std::string join(const std::vector<std::string>& v) {
  std::string s;
  for (const auto& x : v) s += (s.empty() ? "" : ",") + x;
  return s;
}

std::string wire(int domain) { return " --domain " + std::to_string(domain) + " --transport loopback"; }

// Waits until `record` has said on stderr that it is recording (its signal
// handler is in place and its readers exist).
bool recording_started(const std::string& err_path) {
  return eventually([&] { return read_bytes(err_path).find("record: ") != std::string::npos; }, 20);
}

TEST(DdsCli, BridgeThenRecordGivesTheSameMessages) {
  TempDir dir;
  auto sim = run(sensvla_binary() + " simulate --out " + dir.file("sim") +
                 " --sequences 1 --seed 4 --duration 3 --scenario loading --quiet --json");
  ASSERT_EQ(sim.exit_code, 0) << sim.err;
  const std::string file = json::parse(sim.out)["files"][0]["path"];
  const Recorded original = read_recording(file);
  std::vector<std::string> topics;
  for (const auto& [topic, p] : original.payloads) {
    if (!is_node_output(topic)) topics.push_back(topic + "=" + original.types.at(topic));
  }
  ASSERT_GE(topics.size(), 10u);

  Background record(sensvla_binary() + " record --topics " + join(topics) + " --out " + dir.file("rec.mcap") +
                        " --duration 60 --json" + wire(domains::kCliRoundTrip),
                    dir.file("record.json"), dir.file("record.err"));
  ASSERT_TRUE(record.started());
  ASSERT_TRUE(recording_started(dir.file("record.err"))) << read_bytes(dir.file("record.err"));
  auto bridge = run(sensvla_binary() + " bridge --mcap " + file + " --rate 1 --wait-for-subscribers 1 --json" +
                    wire(domains::kCliRoundTrip));
  ASSERT_EQ(bridge.exit_code, 0) << bridge.err;
  // What is still on its way when the bridge exits arrives within
  // milliseconds; two seconds cover a recorder starved by a loaded machine.
  std::this_thread::sleep_for(std::chrono::seconds(2));
  record.signal(SIGINT);
  ASSERT_EQ(record.wait(15), 0) << read_bytes(dir.file("record.err"));
  const json rec = json::parse(read_bytes(dir.file("record.json")));
  const json pub = json::parse(bridge.out);
  EXPECT_TRUE(rec["stopped"].get<bool>());
  EXPECT_EQ(pub["malformed"], 0);
  EXPECT_EQ(pub["write_failures"], 0);
  EXPECT_NEAR(pub["realtime_factor"].get<double>(), 1.0, 0.05) << pub.dump();

  // Every bridged message, bit for bit, in order; nothing else.
  const Recorded got = read_recording(dir.file("rec.mcap"));
  size_t bridged = 0;
  for (const auto& [topic, payloads] : original.payloads) {
    if (is_node_output(topic)) {
      EXPECT_EQ(got.payloads.count(topic), 0u) << topic;
      continue;
    }
    bridged += payloads.size();
    ASSERT_EQ(got.payloads.count(topic), 1u) << topic << " was not recorded";
    EXPECT_EQ(got.types.at(topic), original.types.at(topic));
    const auto& rec_payloads = got.payloads.at(topic);
    if (rec_payloads.size() != payloads.size()) {
      size_t first_missing = 0;
      while (first_missing < rec_payloads.size() && rec_payloads[first_missing] == payloads[first_missing]) ++first_missing;
      ADD_FAILURE() << topic << ": " << rec_payloads.size() << " of " << payloads.size()
                    << " recorded, the first missing is #" << first_missing << "; record said "
                    << rec["topics"].dump();
      continue;
    }
    for (size_t i = 0; i < payloads.size(); ++i) ASSERT_EQ(rec_payloads[i], payloads[i]) << topic << " #" << i;
  }
  EXPECT_EQ(got.messages, bridged);
  EXPECT_EQ(pub["messages"].get<size_t>(), bridged);
  EXPECT_EQ(rec["messages"].get<size_t>(), bridged);

  // Timing: each recorded log time (reception) minus the original log time
  // is the same constant (start-up offset plus delivery) for every message,
  // up to scheduling and delivery jitter on a shared machine.
  std::vector<double> shift_ms;
  for (const auto& [topic, t] : got.log_times) {
    const auto& o = original.log_times.at(topic);
    for (size_t i = 0; i < t.size(); ++i) shift_ms.push_back((static_cast<double>(t[i]) - static_cast<double>(o[i])) * 1e-6);
  }
  std::vector<double> sorted = shift_ms;
  std::nth_element(sorted.begin(), sorted.begin() + static_cast<std::ptrdiff_t>(sorted.size() / 2), sorted.end());
  const double median_shift = sorted[sorted.size() / 2];
  std::vector<double> err_ms;
  for (double d : shift_ms) err_ms.push_back(std::abs(d - median_shift));
  std::sort(err_ms.begin(), err_ms.end());
  const double p50 = err_ms[err_ms.size() / 2], p99 = err_ms[err_ms.size() * 99 / 100], max = err_ms.back();
  // Bounds for a 2-core machine running other tests beside this one
  // (ctest -j): the measured p50 is ~0.03 ms, and p99 stalls of tens of ms
  // come from the scheduler, not from the bridge's clock.
  EXPECT_LT(p50, 10.0) << "median timing error " << p50 << " ms";
  EXPECT_LT(p99, 250.0) << "p99 timing error " << p99 << " ms";
  EXPECT_LT(max, 1000.0) << "largest timing error " << max << " ms";
  std::printf("bridge -> record: %zu messages, timing error p50 %.3f ms, p99 %.3f ms, max %.3f ms; %.1f msg/s, %.2f MB/s\n",
              bridged, p50, p99, max, pub["messages_per_s"].get<double>(), pub["mb_per_s"].get<double>());
}

TEST(DdsCli, RecordEndsCleanlyOnSignals) {
  for (int sig : {SIGINT, SIGTERM}) {
    TempDir dir;
    Background record(sensvla_binary() + " record --topics /vehicle/command,/runtime/status --out " +
                          dir.file("r.mcap") + " --duration 60 --json" + wire(domains::kCliStop),
                      dir.file("out.json"), dir.file("err.txt"));
    ASSERT_TRUE(recording_started(dir.file("err.txt"))) << read_bytes(dir.file("err.txt"));
    std::this_thread::sleep_for(std::chrono::milliseconds(500));
    const auto t0 = std::chrono::steady_clock::now();
    record.signal(sig);
    ASSERT_EQ(record.wait(10), 0) << read_bytes(dir.file("err.txt"));
    EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(), 3.0);
    const json doc = json::parse(read_bytes(dir.file("out.json")));
    EXPECT_TRUE(doc["stopped"].get<bool>());
    EXPECT_EQ(doc["messages"], 0);
    // A valid, empty recording with both channels and their schemas.
    auto reader = io::McapReader::open(dir.file("r.mcap"));
    EXPECT_TRUE(reader->indexed());
    std::map<std::string, std::string> schemas;
    for (const auto& [id, c] : reader->channels()) schemas[c.topic] = reader->schemas().at(c.schema_id).name;
    EXPECT_EQ(schemas["/vehicle/command"], "sensvla_msgs/msg/LoaderCommand");
    EXPECT_EQ(schemas["/runtime/status"], "diagnostic_msgs/msg/DiagnosticArray");
  }
}

// A handmade half-second recording: IMU at 100 Hz, stamps 2 ms before log times.
std::string write_imu_recording(const TempDir& dir) {
  const std::string path = dir.file("imu.mcap");
  io::McapWriter w(path);
  const uint16_t ch = io::add_ros2_channel<io::msg::Imu>(w, "/sensors/imu_cab");
  io::testing::RandomMessages r(2);
  for (int k = 0; k < 50; ++k) {
    io::msg::Imu imu = r.imu();
    const uint64_t t = 5'000'000'000ull + k * 10'000'000ull;
    imu.header.stamp = io::time_from_ns(t - 2'000'000);
    const auto bytes = io::encode(imu);
    w.write_message(ch, t, t, bytes.data(), bytes.size());
  }
  w.close();
  return path;
}

TEST(DdsCli, BridgeLoopsRestampsAndScalesTime) {
  set_intraprocess_delivery(false);
  TempDir dir;
  const std::string file = write_imu_recording(dir);
  Participant us(loopback(domains::kCliLoop));
  std::mutex mutex;
  std::vector<int64_t> stamps, received;
  Reader reader = us.create_reader<io::msg::Imu>(topic_spec("/sensors/imu_cab"),
                                                 [&](const io::msg::Imu& m, const Sample& s) {
                                                   std::lock_guard<std::mutex> lock(mutex);
                                                   stamps.push_back(static_cast<int64_t>(io::time_to_ns(m.header.stamp)));
                                                   received.push_back(s.receive_ns);
                                                 });
  // Three passes of 0.5 s at twice real time: 0.75 s of wall time.
  auto res = run(sensvla_binary() + " bridge --mcap " + file +
                 " --loop --duration 0.74 --rate 2 --restamp --wait-for-subscribers 1 --json" + wire(domains::kCliLoop));
  ASSERT_EQ(res.exit_code, 0) << res.err;
  const json doc = json::parse(res.out);
  EXPECT_EQ(doc["loops"], 3);
  EXPECT_NEAR(doc["messages"].get<double>(), 147, 4) << doc.dump();
  EXPECT_NEAR(doc["realtime_factor"].get<double>(), 2.0, 0.1);
  EXPECT_NEAR(doc["recording_s"].get<double>(), 1.47, 0.05);
  ASSERT_TRUE(eventually([&] {
    std::lock_guard<std::mutex> lock(mutex);
    return stamps.size() + 2 >= doc["messages"].get<size_t>();
  }, 3));
  std::lock_guard<std::mutex> lock(mutex);
  for (size_t i = 0; i < stamps.size(); ++i) {
    // On the wall clock: a stamp is its message's publication time, less the
    // recorded 2 ms stamp-to-log offset at rate 2, within delivery delay.
    const double behind_ms = (received[i] - stamps[i]) * 1e-6;
    EXPECT_GT(behind_ms, 0.9) << i;
    EXPECT_LT(behind_ms, 250.0) << i;  // generous: a loaded 2-core machine delays deliveries by tens of ms
    // Periodic across the loop seam: 5 ms steps (10 ms at rate 2).
    if (i > 0) {
      EXPECT_NEAR((stamps[i] - stamps[i - 1]) * 1e-6, 5.0, 0.01) << i;
    }
  }
}

TEST(DdsCli, BridgeAsFastAsPossiblePublishesEverything) {
  TempDir dir;
  const std::string file = write_imu_recording(dir);
  auto res = run(sensvla_binary() + " bridge --mcap " + file + " --rate 0 --json --topics /sensors/imu_cab" +
                 wire(domains::kCliLoop + 1));
  ASSERT_EQ(res.exit_code, 0) << res.err;
  const json doc = json::parse(res.out);
  EXPECT_EQ(doc["messages"], 50);
  EXPECT_GT(doc["realtime_factor"].get<double>(), 5.0);
  EXPECT_EQ(doc["topics"][0]["qos"], "best_effort/volatile/5");
}

TEST(DdsCli, BadInputIsExitTwoWithOneLine) {
  TempDir dir;
  const std::string file = write_imu_recording(dir);
  sensvla::testing::write_bytes(dir.file("not.mcap"), "hello");
  const std::string lo = " --transport loopback --domain 150";
  struct Case {
    std::string args, error;
  };
  const std::vector<Case> cases = {
      {"bridge --simulate --scenario mining" + lo, "--scenario must be loading or driving"},
      {"bridge" + lo, "bridge: give --mcap FILE"},
      {"bridge --mcap " + dir.file("not.mcap") + lo, "not an MCAP file"},
      {"bridge --mcap " + dir.file("missing.mcap") + lo, "missing.mcap"},
      {"bridge --mcap " + file + " --rate -1" + lo, "--rate -1"},
      {"bridge --mcap " + file + " --rate 0 --restamp" + lo, "--restamp needs a rate > 0"},
      {"bridge --mcap " + file + " --topics /vehicle/odom" + lo, "no channel on topic /vehicle/odom"},
      {"bridge --mcap " + file + " --domain 300 --transport loopback", "DDS domain 300: expected 0..232"},
      {"bridge --mcap " + file + " --transport tcp", "transport 'tcp'"},
      {"record --topics /vehicle/odom --out " + dir.file("o.mcap") + " --duration 0" + lo, "--duration 0"},
      {"record --topics /my/topic --out " + dir.file("o.mcap") + " --duration 1" + lo,
       "topic /my/topic is not a SPEC topic"},
      {"record --topics vehicle/odom --out " + dir.file("o.mcap") + " --duration 1" + lo, "topic 'vehicle/odom'"},
      {"record --topics /vehicle/odom=std_msgs/String --out " + dir.file("o.mcap") + " --duration 1" + lo,
       "carries nav_msgs/msg/Odometry"},
      {"record --topics /vehicle/odom --out " + dir.file("no/such/dir/o.mcap") + " --duration 1" + lo,
       "cannot create output file"},
  };
  for (const auto& c : cases) {
    auto r = run(sensvla_binary() + " " + c.args);
    EXPECT_EQ(r.exit_code, 2) << c.args << "\n" << r.err;
    EXPECT_NE(r.err.find(c.error), std::string::npos) << c.args << "\n" << r.err;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << c.args << "\n" << r.err;
  }
  auto r = run("ROS_DOMAIN_ID=abc " + sensvla_binary() + " bridge --mcap " + file + " --transport loopback");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("ROS_DOMAIN_ID='abc'"), std::string::npos) << r.err;
  EXPECT_FALSE(std::filesystem::exists(dir.file("o.mcap")));
}

}  // namespace
}  // namespace sensvla::dds
