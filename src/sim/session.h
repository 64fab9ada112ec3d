// A simulated sequence as a session that a caller steps one control tick
// at a time: the closed loop (`sensvla drive`, SPEC §10) moves the machine
// with its own commands, reads the sensor messages when they arrive and
// reads the ground truth (machine, scene, expert, physics events) beside
// them. simulate_sequence() is a Session stepped with the scripted operator
// until done(), so a dataset file and a session's file are one code path.
//
//   Session s(options, index, {"out.mcap", /*tap=*/true});
//   while (!s.done()) {
//     s.take_messages(&inbox);        // log time <= s.now_ns()
//     s.step(&command);               // 40 ms of 1 ms physics steps
//   }
//   SequenceResult r = s.finish();
//
// Time: a tick starts at now_ns() (= start_ns() + 40 ms x ticks stepped);
// step() runs the physics from there to the next tick and emits what the
// sensors measured on the way, each message at its log time (stamp +
// transport latency) with the Recorder's drops and outages. Not
// thread-safe: one thread steps and reads a session.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "io/ros_messages.h"
#include "sim/machine.h"
#include "sim/operator.h"
#include "sim/scene.h"
#include "sim/simulator.h"

namespace sensvla::sim {

// One message as it reaches a subscriber: topic index (sim::Topic of
// recorder.h, kEvents for /ground_truth/events), header stamp, arrival (log)
// time, CDR bytes (as in the MCAP; shared with the recorder's queue).
struct SimMessage {
  int topic = 0;
  uint64_t stamp_ns = 0, log_ns = 0;
  std::shared_ptr<const std::vector<uint8_t>> data;
};

// Ground-truth events of SPEC §10 ("/ground_truth/events"): kind "fill" |
// "dump" | "collision" | "tunnel_exit", t = seconds from episode start, json
// = the whole std_msgs/String payload, one JSON object, e.g.
// {"event":"dump","t":31.2,"m3":2.7,"on_target":true}.
struct SimEvent {
  std::string kind;
  double t = 0;
  std::string json;
};

struct SessionOptions {
  std::string mcap_path;  // "" = no file
  // Keep every emitted message for take_messages(), and record the events
  // as /ground_truth/events (the closed loop; datasets leave both off, so
  // their files do not change).
  bool tap = false;
};

class Session {
 public:
  // Throws BadInput on invalid options (validate()).
  Session(const SimOptions& options, int index, const SessionOptions& session);
  ~Session();
  Session(const Session&) = delete;
  Session& operator=(const Session&) = delete;

  uint64_t start_ns() const;  // the recording's start stamp
  uint64_t now_ns() const;    // stamp of the next control tick
  double time_s() const;      // seconds since start of the next tick
  bool done() const;          // duration reached

  // One control tick = 40 ms of physics (the last one may be shorter).
  // external == nullptr: the scripted operator drives. Otherwise the
  // machine follows *external (vx, articulation, boom_rate, bucket_rate;
  // its header is ignored) while the operator still runs on the real
  // machine state to decide phase and prompt. The /vehicle/command emitted
  // is the command that moved the machine.
  void step(const io::msg::LoaderCommand* external = nullptr);
  // Messages with log time <= now_ns(), in log-time order, appended to *out
  // since the last call (tap only; nothing without it). Drops and outages
  // as in the file. A BEV label is computed when its sweep ends and logged
  // at its stamp, so it arrives up to a sweep (100 ms) after its log time.
  void take_messages(std::vector<SimMessage>* out);

  // Ground truth.
  const Machine& machine() const;
  const Scene& scene() const;
  const Operator& expert() const;
  io::msg::LoaderCommand expert_command() const;  // what the operator commanded at the last tick
  const std::vector<SimEvent>& events() const;    // all so far
  // Collision onsets: ticks where a footprint corner touches a wall, the
  // dump target (truck, hopper), a rock or leaves the tunnel corridor,
  // after a tick where none did.
  int collisions() const;
  // Smallest distance so far, metres, between the machine's footprint and
  // those obstacles (the pile is not one); 0 or less while touching.
  // +inf with no obstacle in the scene.
  double min_clearance_m() const;
  // Furthest arc length the machine's base (the articulation joint)
  // reached along the tunnel centreline so far; 0 on the surface.
  double tunnel_progress_m() const;

  // Closes the file (if any); the result as simulate_sequence returns it.
  // Call once, after the last step().
  SequenceResult finish();

 private:
  class Run;
  std::unique_ptr<Run> run_;
};

}  // namespace sensvla::sim
