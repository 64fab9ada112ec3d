// Sequences and datasets: which scenario a sequence gets, option checks,
// and the dataset loop over worker threads. One sequence is a Session
// (session.cpp, the physics and sensor loop) stepped by the scripted
// operator to its end.
#include "sim/simulator.h"

#include <atomic>
#include <cstdio>
#include <filesystem>
#include <mutex>
#include <thread>

#include "core/error.h"
#include "core/format.h"
#include "sim/recorder.h"
#include "sim/session.h"

namespace sensvla::sim {

Scenario scenario_for(const SimOptions& o, int index) {
  if (o.scenario == "loading") return Scenario::Loading;
  if (o.scenario == "driving") return Scenario::Driving;
  Rng rng(o.seed, static_cast<uint64_t>(index), "scenario");
  return rng.chance(0.5) ? Scenario::Loading : Scenario::Driving;
}

std::string sequence_file_name(int index, Scenario scenario) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "seq_%05d_%s.mcap", index, scenario_name(scenario));
  return buf;
}

void validate(const SimOptions& options) {
  if (options.scenario != "loading" && options.scenario != "driving" && options.scenario != "mixed")
    throw_bad_input("--scenario: expected loading, driving or mixed, got '" + options.scenario + "'");
  if (!(options.duration_s >= 1 && options.duration_s <= 3600))
    throw_bad_input("--duration: expected 1..3600 seconds, got " + format_number("%g", options.duration_s));
  if (!options.force_outage.empty()) {
    bool known = false;
    for (int t = 0; t < kTopicCount; ++t) known |= options.force_outage == topic_name(t);
    if (!known) throw_bad_input("outage topic: '" + options.force_outage + "' is not a recorded topic");
  }
}

bool profile_guided_build() {
#ifdef SENSVLA_SIM_PROFILE_GUIDED
  return true;
#else
  return false;
#endif
}

SequenceResult simulate_sequence(const SimOptions& options, int index, const std::string& path) {
  Session session(options, index, SessionOptions{path, false});
  while (!session.done()) session.step();
  return session.finish();
}

std::vector<SequenceResult> simulate_dataset(const SimOptions& options, const std::string& out_dir, int count,
                                             int jobs, const std::function<void(double)>& progress) {
  validate(options);
  if (count < 1) throw_bad_input("--sequences: expected >= 1, got " + std::to_string(count));
  if (jobs < 1) throw_bad_input("--jobs: expected >= 1, got " + std::to_string(jobs));
  std::error_code ec;
  std::filesystem::create_directories(out_dir, ec);
  if (ec || !std::filesystem::is_directory(out_dir))
    throw_bad_input(out_dir + ": cannot create the output directory (" + ec.message() + ")");
  std::vector<SequenceResult> results(count);
  std::vector<std::exception_ptr> errors(count);
  std::atomic<int> next{0};
  std::mutex mutex;
  auto worker = [&] {
    for (int i; (i = next.fetch_add(1)) < count;) {
      try {
        const std::string path = out_dir + "/" + sequence_file_name(i, scenario_for(options, i));
        results[i] = simulate_sequence(options, i, path);
        std::lock_guard<std::mutex> lock(mutex);
        if (progress) progress(options.duration_s);
      } catch (...) {
        errors[i] = std::current_exception();
      }
    }
  };
  std::vector<std::thread> threads;
  for (int j = 0; j < std::min(jobs, count); ++j) threads.emplace_back(worker);
  for (auto& t : threads) t.join();
  for (auto& e : errors)
    if (e) std::rethrow_exception(e);
  return results;
}

}  // namespace sensvla::sim
