// Sequence and dataset simulation: the 1 ms physics loop that runs the
// operator, the machine and every sensor stream, and records one MCAP per
// sequence (SPEC §2). A sequence is a pure function of (options, index):
// every random choice comes from a stream named after its purpose (rng.h)
// and the recording's start time derives from the seed, so files are
// byte-identical for any --jobs.
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "sim/presets.h"
#include "sim/scene.h"

namespace sensvla::sim {

inline constexpr const char* kSimulatorVersion = "sensvla-sim 1";

struct SimOptions {
  Preset preset = demo_preset();
  std::string scenario = "mixed";  // loading | driving | mixed (each sequence draws one)
  double duration_s = 60;
  uint64_t seed = 0;
  bool faults = true;              // outages / missing calibration per preset.faults shares, timing faults
  // Forced faults (tests, targeted datasets): a topic name to silence for
  // [outage_start_s, outage_end_s), and "tf:<frame>" or "camera_info:<camera>".
  std::string force_outage;
  double outage_start_s = 0, outage_end_s = 0;
  std::string force_missing_calibration;
  double drop_scale = 1.0;         // multiplies every stream's drop probability
  bool write_bev = true;
  // Per-pixel class and depth of every rendered camera frame as
  // /ground_truth/camera_{front,rear}/labels (docs/sim.md "Camera labels";
  // `simulate --camera-labels`). Off by default: existing datasets stay
  // byte-identical, and the labels are ~2x a frame's JPEG.
  bool camera_labels = false;
  // The scene is sized for this long (the tunnel's length grows with it,
  // scene.cpp); 0 = duration_s. The closed loop gives the machine more time
  // than the tunnel needs, so finishing it is possible.
  double scene_duration_s = 0;
};

struct StageTimes {
  // CPU seconds of the simulating thread; world = machine, operator,
  // control tick and the small streams (IMU, odometry, joints, command,
  // camera info: the main loop less the other stages).
  double world = 0, lidar = 0, cameras = 0, bev = 0, recording = 0;
};

struct SequenceResult {
  int index = 0;
  std::string path, scenario;
  uint64_t start_ns = 0;
  uint64_t messages = 0, bytes = 0, dropped = 0, suppressed = 0;
  double sim_seconds = 0;
  std::string outage;               // "topic@start-end" or empty
  std::string missing_calibration;  // what is missing, or empty
  int loading_cycles = 0;
  double dumped_m3 = 0, tunnel_progress_m = 0, tunnel_length_m = 0;
  bool collision = false;
  StageTimes times;
};

// The scenario sequence `index` gets (mixed: drawn from its own stream).
Scenario scenario_for(const SimOptions& options, int index);
std::string sequence_file_name(int index, Scenario scenario);
// Throws BadInput on invalid options (unknown scenario, bad duration).
void validate(const SimOptions& options);

// Whether this library was compiled with a training profile
// (SENSVLA_SIM_PGO, docs/sim.md "Profile-guided build"); benchmarks print it.
bool profile_guided_build();

SequenceResult simulate_sequence(const SimOptions& options, int index, const std::string& path);

// Simulates sequences [0, count) into out_dir with `jobs` threads; progress
// receives simulated seconds as they complete (called from worker threads,
// serialised by the caller's lock-free contract: it is called under a mutex).
std::vector<SequenceResult> simulate_dataset(const SimOptions& options, const std::string& out_dir, int count,
                                             int jobs, const std::function<void(double)>& progress = {});

}  // namespace sensvla::sim
