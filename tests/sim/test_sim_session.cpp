// The steppable simulator session (sim/session.h): stepped by the scripted
// operator it writes simulate_sequence's file byte for byte; its tap hands
// out exactly the file's messages, each no earlier than its log time; an
// external command moves the machine as the drivetrain allows; the expert
// produces the physics events of SPEC §10.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <tuple>

#include "io/mcap_reader.h"
#include "io/ros_messages.h"
#include "sim/recorder.h"
#include "sim/session.h"
#include "sim/simulator.h"
#include "test_util.h"

namespace sensvla::sim {
namespace {

using sensvla::testing::read_bytes;
using sensvla::testing::TempDir;

SimOptions short_options(const std::string& scenario, double seconds) {
  SimOptions o;
  o.scenario = scenario, o.duration_s = seconds, o.seed = 42;
  o.faults = false, o.write_bev = false;
  return o;
}

// (topic name, log time, bytes) of every message of a file.
using Row = std::tuple<std::string, uint64_t, std::vector<uint8_t>>;
std::vector<Row> file_rows(const std::string& path) {
  auto reader = io::McapReader::open(path);
  std::vector<Row> rows;
  reader->read_messages({}, [&](const io::MessageView& m) {
    rows.emplace_back(m.channel->topic, m.log_time, std::vector<uint8_t>(m.data, m.data + m.size));
  });
  return rows;
}

// The header stamp of a CDR message that starts with std_msgs/Header
// (after the 4-byte encapsulation: int32 sec, uint32 nanosec).
uint64_t header_stamp(const std::vector<uint8_t>& cdr) {
  int32_t sec;
  uint32_t nsec;
  std::memcpy(&sec, cdr.data() + 4, 4);
  std::memcpy(&nsec, cdr.data() + 8, 4);
  return static_cast<uint64_t>(sec) * 1000000000ull + nsec;
}

// Steps to the end with the expert, taking the tap after every tick and
// checking that nothing arrives before its log time.
std::vector<SimMessage> drain(Session& s) {
  std::vector<SimMessage> all, batch;
  while (!s.done()) {
    s.step();
    batch.clear();
    s.take_messages(&batch);
    for (const SimMessage& m : batch) EXPECT_LE(m.log_ns, s.now_ns()) << topic_name(m.topic);
    for (size_t i = 1; i < batch.size(); ++i) EXPECT_LE(batch[i - 1].log_ns, batch[i].log_ns);
    all.insert(all.end(), batch.begin(), batch.end());
  }
  return all;
}

TEST(SimSession, SteppedByTheExpertWritesSimulateSequencesFile) {
  TempDir dir;
  SimOptions o = short_options("loading", 2);
  o.faults = true, o.write_bev = true, o.drop_scale = 20;  // drops and jitter on every stream
  o.force_outage = "/sensors/imu_cab", o.outage_start_s = 0.5, o.outage_end_s = 1.2;
  const SequenceResult a = simulate_sequence(o, 1, dir.file("a.mcap"));
  Session s(o, 1, SessionOptions{dir.file("b.mcap"), false});
  int ticks = 0;
  std::vector<SimMessage> none;
  while (!s.done()) {
    EXPECT_EQ(s.now_ns(), s.start_ns() + 40000000ull * ticks);
    s.step();
    s.take_messages(&none);  // no tap: nothing, and no effect on the file
    ++ticks, (void)s.machine().state(), (void)s.events();
  }
  const SequenceResult b = s.finish();
  EXPECT_EQ(ticks, 51);  // ticks at 0, 40, ..., 2000 ms
  EXPECT_TRUE(none.empty());
  EXPECT_EQ(read_bytes(dir.file("a.mcap")), read_bytes(dir.file("b.mcap")));
  EXPECT_EQ(a.messages, b.messages);
  EXPECT_EQ(a.dropped, b.dropped);
  EXPECT_GT(b.dropped, 0u);
  EXPECT_GT(b.suppressed, 0u);
  for (const Row& r : file_rows(dir.file("b.mcap"))) EXPECT_NE(std::get<0>(r), "/ground_truth/events");
}

TEST(SimSession, TapDeliversTheFilesMessagesAtTheirLogTimes) {
  TempDir dir;
  SimOptions o = short_options("loading", 2);
  o.faults = true, o.write_bev = true, o.drop_scale = 20;
  o.force_outage = "/sensors/lidar_rear/points", o.outage_start_s = 0.3, o.outage_end_s = 1.0;
  Session s(o, 0, SessionOptions{dir.file("t.mcap"), true});
  std::vector<SimMessage> tapped = drain(s);
  const uint64_t end = s.now_ns();
  const SequenceResult r = s.finish();
  EXPECT_GT(r.dropped, 0u);
  EXPECT_GT(r.suppressed, 0u);
  // The file holds what was tapped, plus what arrives after the last tick.
  std::vector<Row> in_file;
  for (Row& row : file_rows(dir.file("t.mcap")))
    if (std::get<1>(row) <= end) in_file.push_back(std::move(row));
  std::vector<Row> from_tap;
  int clouds_rear = 0;
  for (const SimMessage& m : tapped) {
    from_tap.emplace_back(topic_name(m.topic), m.log_ns, *m.data);
    clouds_rear += m.topic == kLidarRear;
    if (m.topic != kTfStatic && m.topic != kPrompt && m.topic != kEvents) {
      EXPECT_EQ(m.stamp_ns, header_stamp(*m.data)) << topic_name(m.topic);
    }
  }
  EXPECT_LT(clouds_rear, 14);  // 0.7 s of 2 s silenced
  EXPECT_GT(clouds_rear, 6);
  // Equal log times keep emission order in both; the BEV labels come late
  // in the tap (session.h), so compare in one order.
  std::sort(in_file.begin(), in_file.end());
  std::sort(from_tap.begin(), from_tap.end());
  ASSERT_EQ(in_file.size(), from_tap.size());
  EXPECT_TRUE(in_file == from_tap);
  EXPECT_GT(in_file.size(), 800u);
}

// (3) The machine under external commands: still at zero, forward at vx.
TEST(SimSession, ExternalZeroCommandHoldsTheMachineStill) {
  Session s(short_options("loading", 3), 0, SessionOptions{});
  const MachineState start = s.machine().state();
  io::msg::LoaderCommand zero;
  double max_speed = 0;
  while (!s.done()) {
    s.step(&zero);
    max_speed = std::max(max_speed, std::abs(s.machine().state().speed));
  }
  const MachineState& end = s.machine().state();
  EXPECT_LT(max_speed, 1e-6);
  EXPECT_LT(std::hypot(end.x - start.x, end.y - start.y), 1e-3);
  EXPECT_NEAR(end.boom, start.boom, 1e-6);
  EXPECT_TRUE(s.events().empty());
  EXPECT_EQ(s.collisions(), 0);
  // The expert still ran on the real state: it wanted to drive to the pile.
  EXPECT_GT(s.expert_command().vx, 0.3);
  EXPECT_GT(s.min_clearance_m(), 1.0);
  EXPECT_TRUE(std::isfinite(s.min_clearance_m()));
}

TEST(SimSession, ExternalForwardCommandMovesByVxTimesTime) {
  TempDir dir;
  Session s(short_options("driving", 4), 0, SessionOptions{dir.file("f.mcap"), true});
  const MachineState start = s.machine().state();
  io::msg::LoaderCommand forward;
  forward.vx = 1.0;
  std::vector<SimMessage> inbox;
  while (!s.done()) {
    s.step(&forward);
    s.take_messages(&inbox);
  }
  const MachineState& end = s.machine().state();
  const double along = (end.x - start.x) * std::cos(start.yaw) + (end.y - start.y) * std::sin(start.yaw);
  // 4.001 s at 1 m/s, less the drivetrain's lag (tau 0.35 s, 1.2 m/s^2 limit).
  EXPECT_NEAR(along, 4.0 - 0.35 - 0.1, 0.3);
  EXPECT_NEAR(end.speed, 1.0, 0.02);
  EXPECT_GT(s.tunnel_progress_m(), 8.5);  // starts 6 m in
  // The commands recorded are the ones that moved the machine.
  int commands = 0;
  for (const SimMessage& m : inbox) {
    if (m.topic != kCommand) continue;
    const auto c = io::decode<io::msg::LoaderCommand>(m.data->data(), m.data->size());
    EXPECT_EQ(c.vx, 1.0);
    ++commands;
  }
  EXPECT_GT(commands, 90);
  const io::msg::LoaderCommand bad = [] {
    io::msg::LoaderCommand c;
    c.articulation = std::nan("");
    return c;
  }();
  Session t(short_options("driving", 1), 0, SessionOptions{});
  EXPECT_THROW(t.step(&bad), Error);
}

// (4) The expert's events come from the physics.
TEST(SimSession, ExpertLoadingFillsAndDumpsOnTarget) {
  TempDir dir;
  Session s(short_options("loading", 30), 0, SessionOptions{dir.file("l.mcap"), true});  // first dump ends at 26.5 s
  std::vector<SimMessage> tapped = drain(s);
  s.finish();
  int fills = 0, dumps = 0;
  for (const SimEvent& e : s.events()) {
    EXPECT_EQ(e.json.rfind("{\"event\":\"" + e.kind + "\",\"t\":", 0), 0u) << e.json;
    fills += e.kind == "fill";
    if (e.kind == "dump") {
      ++dumps;
      EXPECT_NE(e.json.find("\"on_target\":true"), std::string::npos) << e.json;
      EXPECT_GT(e.t, s.events().front().t);
    }
  }
  EXPECT_GE(fills, 1);
  EXPECT_GE(dumps, 1);
  EXPECT_EQ(s.collisions(), 0);
  EXPECT_GT(s.min_clearance_m(), 0.0);
  EXPECT_LT(s.min_clearance_m(), 4.0);  // it drove up to the dump target
  EXPECT_NEAR(s.machine().state().dumped_on_target, 2.0, 1.5);
  // Each event is also a /ground_truth/events message at its tick.
  std::vector<std::string> recorded;
  for (const SimMessage& m : tapped)
    if (m.topic == kEvents) {
      recorded.push_back(io::decode<io::msg::String>(m.data->data(), m.data->size()).data);
      EXPECT_EQ(m.log_ns, m.stamp_ns);
    }
  ASSERT_EQ(recorded.size(), s.events().size());
  for (size_t i = 0; i < recorded.size(); ++i) EXPECT_EQ(recorded[i], s.events()[i].json);
  bool in_file = false;
  for (const Row& r : file_rows(dir.file("l.mcap"))) in_file |= std::get<0>(r) == "/ground_truth/events";
  EXPECT_TRUE(in_file);
}

TEST(SimSession, ExpertDrivingProgressesThroughTheTunnel) {
  Session s(short_options("driving", 12), 0, SessionOptions{});
  const double first = s.tunnel_progress_m();
  double last = first;
  bool decreased = false;
  while (!s.done()) {
    s.step();
    decreased |= s.tunnel_progress_m() < last;
    last = s.tunnel_progress_m();
  }
  EXPECT_FALSE(decreased);
  EXPECT_GT(last, first + 10);
  EXPECT_LT(last, s.scene().world.tunnel.length() - 11);
  EXPECT_TRUE(s.events().empty());  // no collision, not at the exit yet
  EXPECT_GT(s.min_clearance_m(), 0.1);
  EXPECT_LT(s.min_clearance_m(), 3.0);
  // The physics' progress and the operator's bookkeeping agree (both the
  // base's arc length at the last tick).
  EXPECT_NEAR(last, s.expert().progress(), 1e-9);
}

// A driver faster than the expert (its steering, 4.5 m/s) reaches the
// exit of an 18 s sequence's tunnel: one tunnel_exit event.
TEST(SimSession, FastDriverReachesTheTunnelExit) {
  Session s(short_options("driving", 18), 0, SessionOptions{});
  const double length = s.scene().world.tunnel.length();
  io::msg::LoaderCommand drive;
  while (!s.done()) {
    drive.vx = 4.5, drive.articulation = s.expert_command().articulation;
    s.step(&drive);
  }
  int exits = 0;
  for (const SimEvent& e : s.events()) {
    if (e.kind != "tunnel_exit") continue;
    ++exits;
    EXPECT_GT(e.t, 12.0) << e.json;
  }
  EXPECT_EQ(exits, 1);
  EXPECT_GT(s.tunnel_progress_m(), length - 10.5);
  EXPECT_LE(s.tunnel_progress_m(), length);
}

}  // namespace
}  // namespace sensvla::sim
