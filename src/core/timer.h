// Wall-clock stopwatch and named stage timers, used by benchmarks and the
// runtime to report where time goes.
#pragma once

#include <chrono>
#include <string>
#include <utility>
#include <vector>

namespace sensvla {

class Stopwatch {
 public:
  Stopwatch() : start_(Clock::now()) {}
  void reset() { start_ = Clock::now(); }
  double seconds() const { return std::chrono::duration<double>(Clock::now() - start_).count(); }
  double millis() const { return seconds() * 1e3; }

 private:
  using Clock = std::chrono::steady_clock;
  Clock::time_point start_;
};

// Accumulates time per named stage, in first-seen order.
//   StageTimes t;  { auto s = t.scope("decode"); ... }  t.seconds("decode")
class StageTimes {
 public:
  class Scope {
   public:
    Scope(StageTimes* owner, size_t slot) : owner_(owner), slot_(slot) {}
    ~Scope() { owner_->stages_[slot_].second.total += watch_.seconds(); owner_->stages_[slot_].second.count++; }
    Scope(const Scope&) = delete;
    Scope& operator=(const Scope&) = delete;

   private:
    StageTimes* owner_;
    size_t slot_;
    Stopwatch watch_;
  };
  struct Stat {
    double total = 0;  // seconds
    long count = 0;
  };

  Scope scope(const std::string& name) { return Scope(this, slot(name)); }
  void add(const std::string& name, double seconds) {
    auto& stat = stages_[slot(name)].second;
    stat.total += seconds;
    stat.count++;
  }
  double seconds(const std::string& name) const {
    for (const auto& [n, s] : stages_) {
      if (n == name) return s.total;
    }
    return 0;
  }
  const std::vector<std::pair<std::string, Stat>>& stages() const { return stages_; }

 private:
  size_t slot(const std::string& name) {
    for (size_t i = 0; i < stages_.size(); ++i) {
      if (stages_[i].first == name) return i;
    }
    stages_.push_back({name, Stat{}});
    return stages_.size() - 1;
  }
  std::vector<std::pair<std::string, Stat>> stages_;
};

}  // namespace sensvla
