// Shared pieces of the DDS tests: loopback participants on a domain of
// their own per test (so ctest -j runs them side by side without one
// test's traffic reaching another), random messages of the two runtime
// types, one payload per known topic, polling with a deadline, and a
// background process for the CLI round trips.
#pragma once

#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <functional>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include "dds/participant.h"
#include "dds/topics.h"
#include "io/io_test_util.h"
#include "io/runtime_messages.h"

extern char** environ;

namespace sensvla::dds::testing {

// Domain ids, one per test that touches the wire. Unit tests 100-139, CLI
// tests 140-159, Cyclone interop 160-199; the default domain 0 is never used.
namespace domains {
inline constexpr int kRoundTrip = 101, kBigCloud = 102, kMalformed = 103, kTypedMalformed = 104, kLatched = 105,
                     kIsolationA = 106, kIsolationB = 107, kLifetimes = 108, kCallbackThrows = 109, kBigEndian = 110,
                     kTypedReader = 111, kSharedMemory = 112;
inline constexpr int kCliRoundTrip = 140, kCliStop = 141, kCliLoop = 142;
inline constexpr int kServeCycle = 150, kServeRestart = 151, kServeModel = 152;  // tests/closed_loop/test_serve*.cpp
inline constexpr int kCycloneToUs = 160, kUsToCyclone = 161, kCommands = 162, kCycloneStream = 163,
                     kRecordInterop = 164;
}  // namespace domains

inline ParticipantOptions loopback(int domain, const std::string& name = "sensvla_test") {
  ParticipantOptions o;
  o.domain = domain;
  o.transport = Transport::Loopback;
  o.name = name;
  return o;
}

// Polls `done` every 2 ms until it holds or `timeout_s` passes.
inline bool eventually(const std::function<bool()>& done, double timeout_s = 10) {
  const auto until = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  while (!done()) {
    if (std::chrono::steady_clock::now() >= until) return done();
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  return true;
}

class RandomRuntimeMessages : public io::testing::RandomMessages {
 public:
  using RandomMessages::RandomMessages;
  io::msg::DiagnosticArray diagnostics() {
    io::msg::DiagnosticArray a;
    a.header = header();
    for (uint32_t i = 0, n = 1 + u32(2); i < n; ++i) {
      io::msg::DiagnosticStatus s;
      s.level = static_cast<uint8_t>(u32(3));
      s.name = "sensvla/" + text();
      s.message = text(12);
      s.hardware_id = text();
      for (uint32_t k = 0, m = u32(5); k < m; ++k) s.values.push_back({text(), text(20)});
      a.status.push_back(s);
    }
    return a;
  }
  io::msg::Path path() {
    io::msg::Path p;
    p.header = header();
    for (uint32_t i = 0, n = u32(10); i < n; ++i) p.poses.push_back({header(), {{real(), real(), real()}, quat()}});
    return p;
  }
};

// One encoded message for every topic of the table, of the topic's type.
struct TopicPayload {
  TopicSpec spec;
  std::vector<uint8_t> cdr;
};

inline std::vector<TopicPayload> one_per_known_topic(uint32_t seed, bool big_endian = false) {
  RandomRuntimeMessages r(seed);
  std::vector<TopicPayload> out;
  for (const TopicSpec& t : known_topics()) {
    std::vector<uint8_t> cdr;
    const std::string& type = t.type;
    if (type == "sensor_msgs/msg/PointCloud2") cdr = io::encode(r.cloud(), big_endian);
    else if (type == "sensor_msgs/msg/CompressedImage") cdr = io::encode(r.compressed_image(), big_endian);
    else if (type == "sensor_msgs/msg/Image") cdr = io::encode(r.image(), big_endian);
    else if (type == "sensor_msgs/msg/CameraInfo") cdr = io::encode(r.camera_info(), big_endian);
    else if (type == "sensor_msgs/msg/Imu") cdr = io::encode(r.imu(), big_endian);
    else if (type == "nav_msgs/msg/Odometry") cdr = io::encode(r.odom(), big_endian);
    else if (type == "sensor_msgs/msg/JointState") cdr = io::encode(r.joints(), big_endian);
    else if (type == "sensvla_msgs/msg/LoaderCommand") cdr = io::encode(r.command(), big_endian);
    else if (type == "tf2_msgs/msg/TFMessage") cdr = io::encode(r.tf(), big_endian);
    else if (type == "std_msgs/msg/String") cdr = io::encode(r.string(), big_endian);
    else if (type == "diagnostic_msgs/msg/DiagnosticArray") cdr = io::encode(r.diagnostics(), big_endian);
    else if (type == "nav_msgs/msg/Path") cdr = io::encode(r.path(), big_endian);
    else throw_internal("test: no generator for " + type);
    out.push_back({t, std::move(cdr)});
  }
  return out;
}

// A shell command line run in the background; stdout and stderr to files.
class Background {
 public:
  Background(const std::string& command, const std::string& out_path, const std::string& err_path) {
    const std::string line = "exec " + command + " >" + out_path + " 2>" + err_path;
    const char* argv[] = {"/bin/sh", "-c", line.c_str(), nullptr};
    if (posix_spawn(&pid_, "/bin/sh", nullptr, nullptr, const_cast<char**>(argv), environ) != 0) pid_ = -1;
  }
  ~Background() {
    if (pid_ > 0 && !exited_) {
      ::kill(pid_, SIGKILL);
      ::waitpid(pid_, nullptr, 0);
    }
  }
  bool started() const { return pid_ > 0; }
  void signal(int sig) const { ::kill(pid_, sig); }
  // The exit status once it has exited within `timeout_s`, else -1.
  int wait(double timeout_s) {
    const auto until = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
    while (!exited_) {
      int status = 0;
      const pid_t r = ::waitpid(pid_, &status, WNOHANG);
      if (r == pid_) {
        exited_ = true;
        code_ = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
        break;
      }
      if (std::chrono::steady_clock::now() >= until) return -1;
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    return code_;
  }

 private:
  pid_t pid_ = -1;
  bool exited_ = false;
  int code_ = -1;
};

}  // namespace sensvla::dds::testing
