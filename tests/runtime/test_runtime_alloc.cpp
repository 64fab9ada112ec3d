// The real-time rule of STYLE.md "Runtime code": after warm-up, a tick (and
// the message summaries, the chunk handoff and the inference request)
// allocates nothing. This executable replaces the global operator new to
// count allocations inside a window that runs 1500 ticks through every
// mode (nominal, a black camera, a sparse lidar, an overrun stop and the
// restart) for each executor.
#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <cstdlib>
#include <new>
#include <vector>

#include "runtime/controller.h"

namespace {

std::atomic<bool> g_counting{false};
std::atomic<long> g_allocations{0};

void* counted(size_t size) {
  if (g_counting.load(std::memory_order_relaxed)) g_allocations.fetch_add(1, std::memory_order_relaxed);
  if (void* p = std::malloc(size == 0 ? 1 : size)) return p;
  throw std::bad_alloc();
}

}  // namespace

void* operator new(size_t size) { return counted(size); }
void* operator new[](size_t size) { return counted(size); }
void* operator new(size_t size, const std::nothrow_t&) noexcept {
  try {
    return counted(size);
  } catch (...) {
    return nullptr;
  }
}
void* operator new[](size_t size, const std::nothrow_t&) noexcept {
  try {
    return counted(size);
  } catch (...) {
    return nullptr;
  }
}
void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, size_t) noexcept { std::free(p); }
void operator delete[](void* p, size_t) noexcept { std::free(p); }

namespace sensvla::runtime {
namespace {

constexpr int64_t kTick = 40'000'000;

// One tick of messages (built with the summary helpers on fixed buffers)
// and, every 3rd tick unless `stall`, a chunk; then the tick and a request.
struct Loop {
  Controller controller;
  std::vector<uint8_t> image = std::vector<uint8_t>(64 * 48 * 3, 90);
  std::vector<uint8_t> cloud = std::vector<uint8_t>(2000 * 16, 0);
  InferenceRequest request;
  Chunk chunk;
  double vx = 0;
  int modes_seen = 0;

  explicit Loop(const ControllerConfig& config) : controller(config) {}

  void step(int tick, bool black, bool sparse, bool stall) {
    const int64_t now = tick * kTick;
    image[static_cast<size_t>(tick % image.size())] ^= 1;  // a new frame each time
    cloud[static_cast<size_t>((tick * 16) % cloud.size())] ^= 1;
    for (StreamId cam : {StreamId::CameraFront, StreamId::CameraRear}) {
      MessageSummary m = camera_summary(cam, now, image.data(), 48, 64, 64 * 3);
      m.black = m.black || (black && cam == StreamId::CameraRear);
      controller.on_message(m);
    }
    for (StreamId lidar : {StreamId::LidarFront, StreamId::LidarRear}) {
      controller.on_message(lidar_summary(lidar, now, cloud.data(), sparse ? 100 : 2000, 16, 0));
    }
    double values[6] = {0.1 * tick, 0.2, 9.8, 0.01, 0.02, vx};
    for (StreamId s : {StreamId::ImuFront, StreamId::ImuRear, StreamId::ImuCab}) {
      controller.on_message(numeric_summary(s, now, values, 6, false));
    }
    MessageSummary odom = numeric_summary(StreamId::Odom, now, values, 6, std::abs(vx) < 0.05);
    odom.vx = vx;
    controller.on_message(odom);
    controller.on_message(numeric_summary(StreamId::Joints, now, values, 3, std::abs(vx) < 0.05));
    if (tick % 3 == 0 && !stall) {
      chunk.obs_stamp_ns = now - 2 * kTick;
      for (int k = 0; k < chunk.steps; ++k) {
        chunk.actions[static_cast<size_t>(k)] = {1.5, 0.1 * (tick % 5), 0.3 * k, 0, 0.1, -0.1};
      }
      (void)controller.on_chunk(chunk);
    }
    const TickOutput out = controller.tick(now);
    vx = out.command.vx;
    modes_seen |= 1 << static_cast<int>(out.mode);
    controller.fill_request(now, &request);
  }

  void run(int from, int to) {
    for (int tick = from; tick < to; ++tick) {
      const int phase = tick % 500;
      step(tick, phase >= 100 && phase < 160, phase >= 200 && phase < 260, phase >= 300 && phase < 380);
    }
  }
};

TEST(RuntimeAllocations, TheCounterSeesAnAllocation) {
  const size_t n = static_cast<size_t>(g_allocations.load() % 7 + 100);
  g_allocations = 0;
  g_counting = true;
  std::vector<double> v(n, 1.0);
  g_counting = false;
  EXPECT_EQ(g_allocations.load(), 1);
  EXPECT_EQ(v.size(), n);
}

TEST(RuntimeAllocations, NonePerTickAfterWarmUp) {
  for (ExecutorKind kind : {ExecutorKind::Receding, ExecutorKind::Ensemble, ExecutorKind::Rtc}) {
    SCOPED_TRACE(executor_kind_name(kind));
    ControllerConfig config;
    config.executor.kind = kind;
    Loop loop(config);
    loop.run(0, 500);  // warm-up: one pass through every mode
    g_allocations = 0;
    g_counting = true;
    loop.run(500, 2000);
    g_counting = false;
    EXPECT_EQ(g_allocations.load(), 0);
    // Every mode was visited.
    EXPECT_EQ(loop.modes_seen, (1 << 0) | (1 << 1) | (1 << 2) | (1 << 3) | (1 << 4));
    EXPECT_GT(loop.controller.status().chunks, 400);
  }
}

}  // namespace
}  // namespace sensvla::runtime
