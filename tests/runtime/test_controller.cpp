// The control tick (runtime/controller.h): startup and the first chunk
// from standstill, the overrun stop and the restart, the chunk checks and
// the handoff, /runtime/status values and their publication, the inference
// request (masks, rtc prefix), and ticks racing a live inference thread.
// A plant feeds healthy summaries of every stream each tick, with odometry
// reporting the last commanded speed (a machine that tracks its command).
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <string>
#include <thread>

#include "runtime/controller.h"

namespace sensvla::runtime {
namespace {

constexpr int64_t kMs = 1'000'000;
constexpr int64_t kTick = 40 * kMs;

class Plant {
 public:
  explicit Plant(Controller* controller, double articulation = 0) : c_(controller), articulation_(articulation) {}
  bool camera_front = true;

  TickOutput step(int tick) {
    const int64_t now = tick * kTick;
    for (StreamId s : kAllStreams) {
      if (s == StreamId::CameraFront && !camera_front) continue;
      MessageSummary m;
      m.stream = s;
      m.stamp_ns = now;
      m.content_hash = static_cast<uint64_t>(tick) * 16 + static_cast<uint64_t>(stream_index(s)) + 1;
      if (stream_kind(s) == StreamKind::Lidar) m.points = 20000;
      if (s == StreamId::Odom) m.vx = vx_;
      if (s == StreamId::Joints) m.articulation = articulation_;
      c_->on_message(m);
    }
    const TickOutput out = c_->tick(now);
    vx_ = out.command.vx;
    articulation_ = out.command.articulation;
    return out;
  }

 private:
  Controller* c_;
  double vx_ = 0, articulation_;
};

Chunk constant_chunk(int64_t obs, double vx, double steer, double arm, double bucket, int64_t arrival = -1) {
  Chunk c;
  c.obs_stamp_ns = obs;
  c.arrival_ns = arrival;
  for (int k = 0; k < c.steps; ++k) c.actions[static_cast<size_t>(k)] = {vx, steer, 0.4 * k, 0, arm, bucket};
  return c;
}

TEST(Controller, HoldsStillUntilTheFirstChunkThenStartsItFromStepZero) {
  Controller c;
  Plant plant(&c, /*articulation=*/0.2);
  TickOutput out = plant.step(0);
  EXPECT_EQ(out.mode, Mode::Stopped);
  EXPECT_TRUE(out.publish_status);
  int nominal_at = -1;
  for (int tick = 1; tick < 30; ++tick) {
    out = plant.step(tick);
    EXPECT_FALSE(out.from_plan);
    EXPECT_DOUBLE_EQ(out.command.vx, 0);
    EXPECT_DOUBLE_EQ(out.command.articulation, 0.2);  // the measured steering, not 0
    if (out.mode == Mode::Nominal && nominal_at < 0) nominal_at = tick;
  }
  EXPECT_EQ(nominal_at, 24);  // every stream clear since tick 0: the 25th clear tick
  EXPECT_EQ(c.status().chunk_age_ms, -1);
  InferenceRequest request;
  c.fill_request(30 * kTick, &request);
  EXPECT_EQ(request.obs_stamp_ns, 30 * kTick);
  EXPECT_FALSE(request.guided);
  // The first inference takes 2 s (cold): from standstill, vx 0, 0.5, 1.0, ...
  Chunk first;
  first.obs_stamp_ns = request.obs_stamp_ns;
  for (int k = 0; k < first.steps; ++k) first.actions[static_cast<size_t>(k)] = {0.5 * k, 0.2, 0, 0, 0, 0};
  for (int tick = 30; tick < 80; ++tick) EXPECT_FALSE(plant.step(tick).from_plan);
  ASSERT_EQ(c.on_chunk(first), ChunkStatus::Accepted);
  out = plant.step(80);
  EXPECT_TRUE(out.from_plan);
  EXPECT_DOUBLE_EQ(out.action[kVx], 0);  // step 0, not step 9 (4.5 m/s) for 2 s of latency
  EXPECT_EQ(c.executor().counters().cold_starts, 1);
  EXPECT_DOUBLE_EQ(c.status().inference_ms, 2000);
  EXPECT_DOUBLE_EQ(c.status().chunk_age_ms, 2000);
  EXPECT_EQ(c.status().chunks, 1);
  out = plant.step(81);
  EXPECT_NEAR(out.action[kVx], 0.1, 1e-12);
  EXPECT_NEAR(out.command.vx, 0.048, 1e-12);  // the acceleration limit, 1.2 m/s^2
  EXPECT_EQ(out.command.header.frame_id, "base_link");
  EXPECT_EQ(out.command.header.stamp.sec, 3);
  EXPECT_EQ(out.command.header.stamp.nanosec, 240'000'000u);
}

TEST(Controller, OverrunStopsWithinTheRampAndTheNextChunkRestartsFromStandstill) {
  Controller c;
  Plant plant(&c);
  auto feed = [&](int tick) {
    if (tick % 3 == 0) {
      const ChunkStatus s = c.on_chunk(constant_chunk((tick - 3) * kTick, 2.0, 0.1, 0.1, 0.2, tick * kTick));
      EXPECT_EQ(s, ChunkStatus::Accepted);
    }
    return plant.step(tick);
  };
  for (int tick = 0; tick < 30; ++tick) (void)plant.step(tick);
  for (int tick = 30; tick <= 150; ++tick) {
    const TickOutput out = feed(tick);
    if (tick >= 40) {
      EXPECT_EQ(out.mode, Mode::Nominal) << c.status().reason;
    }
  }
  EXPECT_NEAR(c.status().inference_ms, 120, 1e-9);
  EXPECT_EQ(c.status().deadline_misses, 0);
  // No chunk after tick 150 (6.0 s).
  int stopping_at = -1, stopped_at = -1;
  TickOutput prev = plant.step(151);
  for (int tick = 152; tick < 220; ++tick) {
    const TickOutput out = plant.step(tick);
    if (out.mode == Mode::Stopping && stopping_at < 0) {
      stopping_at = tick;
      EXPECT_TRUE(out.mode_changed);
      EXPECT_TRUE(out.publish_status);
      EXPECT_NE(std::string(c.status().reason).find("inference: no new chunk for"), std::string::npos);
      EXPECT_EQ(c.status().level, 2);
    }
    if (out.mode == Mode::Stopped && stopped_at < 0) stopped_at = tick;
    if (stopping_at > 0) {
      EXPECT_LE(std::abs(out.command.vx - prev.command.vx), 1.5 * 0.04 + 1e-12);
      EXPECT_DOUBLE_EQ(out.command.articulation, 0.1);
      EXPECT_DOUBLE_EQ(out.command.boom_rate, 0);
      EXPECT_DOUBLE_EQ(out.command.bucket_rate, 0);
      EXPECT_FALSE(out.from_plan);
    }
    prev = out;
  }
  // 600 ms after the last arrival is tick 165; the first tick past it is 166.
  EXPECT_GE(stopping_at, 166);
  EXPECT_LE(stopping_at, 167);
  // 2 m/s at 1.5 m/s^2: 34 ticks, then the measured speed is under 0.05 m/s.
  EXPECT_GE(stopped_at, stopping_at + 32);
  EXPECT_LE(stopped_at, stopping_at + 35);
  EXPECT_DOUBLE_EQ(prev.command.vx, 0);
  EXPECT_EQ(c.status().deadline_misses, 1);  // one gap longer than 200 ms
  // Chunks again from tick 222: 25 clear ticks, then a cold start from standstill.
  int resumed_at = -1;
  for (int tick = 220; tick < 260; ++tick) {
    const TickOutput out = feed(tick);
    if (out.mode == Mode::Nominal && resumed_at < 0) {
      resumed_at = tick;
      EXPECT_TRUE(out.from_plan);
      EXPECT_DOUBLE_EQ(out.action[kVx], 2.0);
      EXPECT_NEAR(out.command.vx, 0.048, 1e-12);
    }
  }
  EXPECT_EQ(resumed_at, 222 + 24);
  EXPECT_EQ(c.executor().counters().cold_starts, 2);
}

TEST(Controller, ChunkChecksAndTheHandoff) {
  Controller c;
  Chunk bad = constant_chunk(0, 1, 0, 0, 0);
  bad.actions[3][kSteer] = NAN;
  EXPECT_EQ(c.on_chunk(bad), ChunkStatus::NonFinite);
  bad = constant_chunk(0, 1, 0, 0, 0);
  bad.steps = 0;
  EXPECT_EQ(c.on_chunk(bad), ChunkStatus::BadSteps);
  EXPECT_EQ(c.on_chunk(constant_chunk(10, 1, 0, 0, 0)), ChunkStatus::Accepted);
  EXPECT_EQ(c.on_chunk(constant_chunk(20, 2, 0, 0, 0)), ChunkStatus::Replaced);
  (void)c.tick(40 * kMs);
  EXPECT_EQ(c.status().chunks, 1);
  EXPECT_EQ(c.status().chunks_overwritten, 1);
  EXPECT_NEAR(c.status().inference_ms, 40 - 20 * 1e-6, 1e-9);  // stamped on arrival by the tick
  EXPECT_EQ(c.on_chunk(constant_chunk(15, 3, 0, 0, 0)), ChunkStatus::Accepted);  // older than the newest
  (void)c.tick(80 * kMs);
  EXPECT_EQ(c.status().chunks, 1);
  EXPECT_EQ(c.status().chunks_refused, 1);
}

TEST(Controller, StatusIsPublishedOnTransitionsAndOnceASecond) {
  Controller c;
  Plant plant(&c);
  std::vector<int> published;
  for (int tick = 0; tick < 130; ++tick) {
    plant.camera_front = tick < 60 || tick > 80;
    const TickOutput out = plant.step(tick);
    if (out.publish_status) published.push_back(tick);
    if (out.mode_changed) {
      EXPECT_TRUE(out.publish_status);
    }
  }
  // Startup, nominal at 24, then 1 s later; the camera is stale from tick 65
  // (more than 200 ms), back at 81 and clear 25 ticks later (105).
  EXPECT_EQ(published, (std::vector<int>{0, 24, 49, 65, 90, 105}));
}

TEST(Controller, RequestCarriesMasksAndTheRtcPrefix) {
  ControllerConfig config;
  config.executor.kind = ExecutorKind::Rtc;
  Controller c(config);
  Plant plant(&c);
  for (int tick = 0; tick < 30; ++tick) (void)plant.step(tick);
  InferenceRequest request;
  c.fill_request(30 * kTick, &request);
  EXPECT_TRUE(request.guided);
  EXPECT_EQ(request.prefix_steps, 0);  // no plan yet: unguided
  // Latency 6 ticks (240 ms): the new chunk's first 2 steps (0 and 200 ms) run meanwhile.
  for (int tick = 30; tick < 80; ++tick) {
    if (tick % 3 == 0) {
      Chunk ramp;
      ramp.obs_stamp_ns = (tick - 6) * kTick;
      ramp.arrival_ns = tick * kTick;
      for (int k = 0; k < ramp.steps; ++k) {
        const double t = static_cast<double>(ramp.obs_stamp_ns) * 1e-9 + 0.2 * k;
        ramp.actions[static_cast<size_t>(k)] = {t, 0, 0, 0, 0, 0};
      }
      ASSERT_EQ(c.on_chunk(ramp), ChunkStatus::Accepted);
    }
    (void)plant.step(tick);
  }
  EXPECT_EQ(c.latency().estimate_ns(), 240 * kMs);
  c.fill_request(80 * kTick, &request);
  ASSERT_EQ(request.prefix_steps, 2);
  EXPECT_NEAR(request.prefix[0][kVx], 3.2, 1e-9);  // the plan's vx = time, at 3.2 s and 3.4 s
  EXPECT_NEAR(request.prefix[1][kVx], 3.4, 1e-9);
  // The plan's continuation follows for the guided solve's soft steps.
  ASSERT_EQ(request.prefix_rows, 2 + c.config().rtc_soft_steps);
  EXPECT_NEAR(request.prefix[2][kVx], 3.6, 1e-9);
  EXPECT_NEAR(request.prefix[3][kVx], 3.8, 1e-9);
  EXPECT_FALSE(request.input.mask_cameras);
  plant.camera_front = false;
  for (int tick = 80; tick < 90; ++tick) (void)plant.step(tick);
  c.fill_request(90 * kTick, &request);
  EXPECT_TRUE(request.input.mask_cameras);
  EXPECT_FALSE(request.input.mask_bev);
  EXPECT_EQ(c.status().mode, Mode::NoCamera);
  EXPECT_EQ(c.status().level, 1);
}

TEST(Controller, TicksRaceALiveInferenceThreadWithoutTornChunks) {
  ControllerConfig config;
  config.executor.kind = ExecutorKind::Rtc;
  Controller c(config);
  Plant plant(&c);
  std::atomic<int64_t> tick_time{0}, published{0};
  std::atomic<bool> stop{false};
  // Publishes chunks as fast as it can, each one's actions all equal to its tag.
  std::thread inference([&] {
    int64_t obs = 0;
    double tag = 0;
    while (!stop) {
      obs = std::max(obs + 1, tick_time.load());
      tag += 1;
      Chunk chunk;
      chunk.obs_stamp_ns = obs;
      for (auto& a : chunk.actions) a.fill(tag * 1e-3);
      (void)c.on_chunk(chunk);
      published.fetch_add(1);
    }
  });
  double last_tag = 0;
  int from_plan = 0;
  for (int tick = 0; tick < 3000; ++tick) {
    tick_time = tick * kTick;
    // Simulated time must not outrun the producer's thread (2 shared cores):
    // each tick waits, with a 1 s wall deadline, for one more publication.
    const int64_t seen = published.load();
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(1);
    while (published.load() == seen && std::chrono::steady_clock::now() < deadline) std::this_thread::yield();
    const TickOutput out = plant.step(tick);
    if (!out.from_plan) continue;
    ++from_plan;
    for (double v : out.action) EXPECT_EQ(v, out.action[0]) << "torn chunk at tick " << tick;
    EXPECT_GE(out.action[0], last_tag - 1e-12);  // newer chunks only (interpolation rounds by an ulp)
    last_tag = out.action[0];
  }
  stop = true;
  inference.join();
  EXPECT_GT(from_plan, 2900);
  EXPECT_GT(c.status().chunks, 2900);
}

}  // namespace
}  // namespace sensvla::runtime
