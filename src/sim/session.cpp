// The session: time advances in 1 ms physics steps; every sensor is a
// stream with a nominal period, its own clock jitter, latency and drops;
// acquisitions land on the 1 ms grid, so a message's header stamp is
// exactly the time of the state it was measured from. A lidar sweep is
// computed when it ends (its points need the machine poses over the whole
// 100 ms), stamped with its start. Each control tick (40 ms) the operator
// acts, the machine digs or dumps, and the ground truth (events,
// collisions, clearance, tunnel progress) is updated from the physics.
#include "sim/session.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <ctime>
#include <cstdio>
#include <cstring>
#include <limits>
#include <map>
#include <utility>

#include "core/error.h"
#include "core/format.h"
#include "io/image_codec.h"
#include "io/pointcloud.h"
#include "sim/camera.h"
#include "sim/recorder.h"
#include "sim/sensors.h"

namespace sensvla::sim {
namespace {

constexpr uint64_t kMs = 1000000;
constexpr int kRing = 256;  // ms of pose history kept (a sweep needs 100)

// Stage times are CPU time of the simulating thread, so that they stay
// meaningful on a loaded machine and with --jobs.
struct CpuClock {
  using time_point = double;
  static double now() {
    timespec ts;
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
    return ts.tv_sec + 1e-9 * ts.tv_nsec;
  }
};
double seconds_since(double t0) { return CpuClock::now() - t0; }
// Ends one timed stage and starts the next on a single clock read: adds the
// time since *t0 to *stage and moves *t0 to now.
void split(double* t0, double* stage) {
  const double t1 = CpuClock::now();
  *stage += t1 - *t0;
  *t0 = t1;
}

struct Snapshot {
  Pose base, front;
  MachineState state;
};

// Acquisition times of one stream on the 1 ms grid.
struct StreamClock {
  double period_ms = 10;
  StreamTiming timing;
  Rng rng;
  int64_t k = 0, next_ms = 0, last_ms = -1;

  void advance() {
    const double jitter = timing.jitter_ms > 0 ? clamp(timing.jitter_ms * rng.normal(), -period_ms / 3, period_ms / 3) : 0;
    next_ms = std::max(last_ms + 1, static_cast<int64_t>(std::llround(k * period_ms + jitter)));
    last_ms = next_ms;
    ++k;
  }
  uint64_t latency_ns() { return static_cast<uint64_t>(timing.latency_ms * (0.5 + rng.uniform()) * 1000) * 1000; }
  bool dropped(double scale) { return timing.drop > 0 && rng.chance(timing.drop * scale); }
};

io::msg::Header header(uint64_t ns, const std::string& frame) { return {io::time_from_ns(ns), frame}; }

io::msg::Transform to_transform(const Pose& p) {
  const Quat q = to_quat(p.R);
  return {{p.t.x, p.t.y, p.t.z}, {q.x, q.y, q.z, q.w}};
}


// 2-D distances between the machine's footprint (two convex quadrilaterals,
// corners counter-clockwise) and the obstacles on the surface.
using Point2 = std::array<double, 2>;
using Quad = std::array<Point2, 4>;

double segment_distance(const Point2& p, const Point2& a, const Point2& b) {
  const double dx = b[0] - a[0], dy = b[1] - a[1];
  const double len2 = dx * dx + dy * dy;
  const double t = len2 > 0 ? clamp(((p[0] - a[0]) * dx + (p[1] - a[1]) * dy) / len2, 0.0, 1.0) : 0.0;
  return std::hypot(p[0] - a[0] - t * dx, p[1] - a[1] - t * dy);
}

bool inside_quad(const Point2& p, const Quad& q) {
  for (int i = 0; i < 4; ++i) {
    const Point2& a = q[i];
    const Point2& b = q[(i + 1) % 4];
    if ((b[0] - a[0]) * (p[1] - a[1]) - (b[1] - a[1]) * (p[0] - a[0]) < 0) return false;
  }
  return true;
}

bool segments_cross(const Point2& a, const Point2& b, const Point2& c, const Point2& d) {
  auto side = [](const Point2& p, const Point2& q, const Point2& r) {
    return (q[0] - p[0]) * (r[1] - p[1]) - (q[1] - p[1]) * (r[0] - p[0]);
  };
  const double d1 = side(a, b, c), d2 = side(a, b, d), d3 = side(c, d, a), d4 = side(c, d, b);
  return ((d1 > 0) != (d2 > 0)) && ((d3 > 0) != (d4 > 0));
}

// 0 when the quadrilaterals overlap, else the smallest vertex-to-edge distance.
double quad_distance(const Quad& a, const Quad& b) {
  double best = std::numeric_limits<double>::infinity();
  for (int i = 0; i < 4; ++i) {
    if (inside_quad(a[i], b) || inside_quad(b[i], a)) return 0;
    for (int j = 0; j < 4; ++j) {
      if (segments_cross(a[i], a[(i + 1) % 4], b[j], b[(j + 1) % 4])) return 0;
      best = std::min({best, segment_distance(a[i], b[j], b[(j + 1) % 4]), segment_distance(b[j], a[i], a[(i + 1) % 4])});
    }
  }
  return best;
}

// Distance from a disc (centre c, radius r) to the quadrilateral, 0 on overlap.
double disc_distance(const Point2& c, double r, const Quad& q) {
  if (inside_quad(c, q)) return 0;
  double best = std::numeric_limits<double>::infinity();
  for (int i = 0; i < 4; ++i) best = std::min(best, segment_distance(c, q[i], q[(i + 1) % 4]));
  return std::max(0.0, best - r);
}

// The obstacles a footprint corner collides with (Session::Run::track_contact).
bool is_obstacle(Material m) { return m == Material::DumpTarget || m == Material::Rock || m == Material::Wall; }

// Where a drive through the tunnel ends: 10 m before the exit portal, where
// the expert halts (docs/sim.md, Operator; it stops a few centimetres past
// 10.3 m), with 0.5 m to spare so that its arrival counts as the exit.
constexpr double kTunnelExitMarginM = 10.5;


// Ground truth kept per control tick (session.h): the fill and pour being
// tracked for the fill / dump events, the contact state for collision
// onsets, and the tunnel bookkeeping.
struct GroundTruth {
  std::vector<SimEvent> events;
  double last_fill = 0, last_dumped = 0;
  double pour_m3 = 0, pour_on_target_m3 = 0, last_on_target = 0;
  bool in_contact = false, exited = false;
  int collisions = 0;
  double min_clearance = std::numeric_limits<double>::infinity();
  double progress = 0;
  int segment = 0;  // tunnel segment of the base at the last tick (search hint)
};

}  // namespace

class Session::Run {
 public:
  Run(const SimOptions& options, int index, const SessionOptions& session);
  void step(const io::msg::LoaderCommand* external);
  void take(std::vector<SimMessage>* out);
  SequenceResult finish();

  uint64_t ns(int64_t ms) const { return result_.start_ns + static_cast<uint64_t>(ms) * kMs; }
  int64_t next_ms() const { return next_ms_; }
  bool done() const { return next_ms_ > total_ms_; }
  const Machine& machine() const { return machine_; }
  const Scene& scene() const { return scene_; }
  const Operator& expert() const { return operator_; }
  const io::msg::LoaderCommand& expert_command() const { return expert_; }
  const GroundTruth& truth() const { return truth_; }

 private:
  void setup_faults();
  void setup_streams();
  const Snapshot& at(int64_t ms) const { return ring_[static_cast<size_t>(std::max<int64_t>(ms, 0) % kRing)]; }
  void control_tick(int64_t ms, const io::msg::LoaderCommand* external);
  void handle_events(int64_t ms);
  void record_static();
  void record_lidar(int which, int64_t start_ms);
  void record_bev(int64_t start_ms);
  void record_camera(int which, int64_t ms);
  void record_imu(int which, int64_t ms);
  void record_state(int topic, int64_t ms);
  std::vector<Spot> lights(const Snapshot& s) const;
  // Ground truth, once per control tick after the machine dug or dumped.
  void update_truth(int64_t ms);
  void track_bucket(int64_t ms);
  void track_contact(int64_t ms);
  void track_tunnel(int64_t ms);
  double clearance(const Quad& body) const;
  void add_event(int64_t ms, const char* kind, const std::string& fields);
  // Into the recorder (outage applied) and, with the tap, the tap's queue.
  template <class T>
  void record(int topic, uint64_t stamp, uint64_t log, const T& m) {
    Recorder::Payload data = recorder_.add(topic, stamp, log, m);
    if (tap_ && data) tapped_.emplace(log, SimMessage{topic, stamp, log, std::move(data)});
  }
  template <class T>
  void emit(int topic, StreamClock& clock, uint64_t stamp, uint64_t ready_ns, const T& m) {
    const uint64_t log = ready_ns + clock.latency_ns();
    if (clock.dropped(opts_.drop_scale)) {
      ++result_.dropped;
      return;
    }
    record(topic, stamp, log, m);
  }

  const SimOptions opts_;  // a copy: a session may outlive its caller's options
  const Preset& preset_;
  int index_;
  bool tap_;
  bool finished_ = false;
  int64_t total_ms_, next_ms_ = 0;  // physics steps 0..total_ms_; next_ms_ starts the next tick
  SequenceResult result_;
  Scene scene_;
  Machine machine_;
  Operator operator_;
  Recorder recorder_;
  std::vector<Snapshot> ring_;
  Command command_;
  io::msg::LoaderCommand expert_;
  std::string prompt_;
  StreamClock clocks_[kTopicCount];
  Rng lidar_rng_[2], camera_rng_[2], imu_rng_[3];
  ImuBias imu_bias_[3];
  std::string missing_tf_, missing_info_;
  std::vector<LidarPoint> points_;
  std::vector<uint8_t> pixels_;
  CameraLabels labels_;
  std::multimap<uint64_t, SimMessage> tapped_;  // by log time; equal times keep emission order
  GroundTruth truth_;
};

Session::Run::Run(const SimOptions& options, int index, const SessionOptions& session)
    : opts_(options),
      preset_(opts_.preset),
      index_(index),
      tap_(session.tap),
      total_ms_(std::llround(options.duration_s * 1000)),
      scene_([&] {
        Rng rng(options.seed, index, "scene");
        return make_scene(scenario_for(options, index), rng,
                          options.scene_duration_s > 0 ? options.scene_duration_s : options.duration_s);
      }()),
      operator_(scene_, [&] {
        Rng rng(options.seed, index, "style");
        return OperatorStyle::draw(rng);
      }(), Rng(options.seed, index, "operator")),
      recorder_(session.mcap_path, [] {
        // zstd's fast mode: on the simulator's data (half of it the BEV
        // labels) level -3 compresses 2.2x faster than level 1 for a file
        // ~9 % larger (docs/sim.md).
        io::WriterOptions w;
        w.zstd_level = -3;
        return w;
      }(), session.tap, options.camera_labels),
      ring_(kRing) {
  result_.index = index, result_.path = session.mcap_path, result_.scenario = scenario_name(scene_.scenario);
  // Recording start: a whole second in 2020-2029 from the seed, never the wall clock.
  result_.start_ns = (1577836800ull + stream_seed(options.seed, index, "start") % 315360000ull) * 1000000000ull;
  MachineState& s = machine_.state();
  s.x = scene_.start_x, s.y = scene_.start_y, s.yaw = scene_.start_yaw;
  s.boom = -0.3, s.bucket = 0.3;
  machine_.step(Command{}, 0.0, &scene_.world);
  for (int i = 0; i < 2; ++i) {
    lidar_rng_[i] = Rng(options.seed, index, i ? "lidar_rear" : "lidar_front");
    camera_rng_[i] = Rng(options.seed, index, i ? "camera_rear" : "camera_front");
  }
  const char* imu_names[3] = {"imu_front", "imu_rear", "imu_cab"};
  for (int i = 0; i < 3; ++i) {
    imu_rng_[i] = Rng(options.seed, index, imu_names[i]);
    Rng bias_rng(options.seed, index, std::string(imu_names[i]) + "_bias");
    imu_bias_[i] = ImuBias::draw(preset_.imu, bias_rng);
  }
  setup_faults();
  setup_streams();
  ring_[0] = {machine_.base_pose(), machine_.front_pose(), machine_.state()};
  record_static();
}

void Session::Run::setup_faults() {
  Rng rng(opts_.seed, index_, "faults");
  const FaultSpec& f = preset_.faults;
  Outage outage;
  if (opts_.faults && rng.chance(f.outage_share)) {
    const int candidates[] = {kLidarFront, kLidarRear, kCameraFront, kCameraRear, kImuFront, kImuRear, kImuCab};
    outage.topic = candidates[rng.integer(0, 6)];
    const double start = rng.uniform(0.15, 0.7) * opts_.duration_s;
    outage.start_ns = ns(std::llround(start * 1000));
    outage.end_ns = ns(std::llround((start + rng.uniform(f.outage_min_s, f.outage_max_s)) * 1000));
  }
  std::string missing;
  if (opts_.faults && rng.chance(f.missing_calibration_share)) {
    const char* options[] = {"tf:lidar_front", "tf:lidar_rear", "tf:camera_front", "tf:camera_rear",
                             "camera_info:camera_front", "camera_info:camera_rear"};
    missing = options[rng.integer(0, 5)];
  }
  if (!opts_.force_outage.empty()) {
    for (int t = 0; t < kTopicCount; ++t)
      if (opts_.force_outage == topic_name(t)) outage.topic = t;
    outage.start_ns = ns(std::llround(opts_.outage_start_s * 1000));
    outage.end_ns = ns(std::llround(opts_.outage_end_s * 1000));
  }
  if (!opts_.force_missing_calibration.empty()) missing = opts_.force_missing_calibration;
  if (outage.topic >= 0) {
    recorder_.set_outage(outage);
    result_.outage = std::string(topic_name(outage.topic)) + "@" +
                     format_number("%.3f", (outage.start_ns - result_.start_ns) * 1e-9) + "-" +
                     format_number("%.3f", (outage.end_ns - result_.start_ns) * 1e-9);
  }
  result_.missing_calibration = missing;
  if (missing.rfind("tf:", 0) == 0) missing_tf_ = missing.substr(3);
  if (missing.rfind("camera_info:", 0) == 0) missing_info_ = missing.substr(12);
}

void Session::Run::setup_streams() {
  const bool timing = opts_.faults && preset_.faults.timing;
  auto init = [&](int topic, double hz, StreamTiming t) {
    if (!timing) t.jitter_ms = 0, t.drop = 0;
    clocks_[topic].period_ms = 1000.0 / hz;
    clocks_[topic].timing = t;
    clocks_[topic].rng = Rng(opts_.seed, index_, std::string("clock:") + topic_name(topic));
    clocks_[topic].advance();
  };
  init(kLidarFront, preset_.lidar_front.rate_hz, preset_.lidar_timing);
  init(kLidarRear, preset_.lidar_rear.rate_hz, preset_.lidar_timing);
  init(kCameraFront, preset_.camera_front.rate_hz, preset_.camera_timing);
  init(kCameraRear, preset_.camera_rear.rate_hz, preset_.camera_timing);
  init(kInfoFront, preset_.camera_info_hz, preset_.state_timing);
  init(kInfoRear, preset_.camera_info_hz, preset_.state_timing);
  for (int t : {kImuFront, kImuRear, kImuCab}) init(t, preset_.imu.rate_hz, preset_.imu_timing);
  init(kOdom, preset_.odom_hz, preset_.state_timing);
  init(kJoints, preset_.joints_hz, preset_.state_timing);
  // Commands define the control tick: on the 40 ms grid, only latency and drops.
  StreamTiming cmd = preset_.state_timing;
  cmd.jitter_ms = 0;
  init(kCommand, preset_.control_hz, cmd);
  init(kPrompt, 1.0, cmd);
  init(kTfStatic, 1.0, cmd);
  clocks_[kPrompt].timing.drop = clocks_[kTfStatic].timing.drop = 0;  // latched topics are never lost
  init(kBev, preset_.lidar_front.rate_hz, StreamTiming{0, 0, 0});
}


void Session::Run::step(const io::msg::LoaderCommand* external) {
  if (done()) return;
  // The world step (machine, operator) is not timed on its own: reading the
  // thread's CPU clock is a system call, and two per 1 ms step cost more
  // than the step. It is the tick's time less the stages timed inside it.
  const StageTimes before = result_.times;
  const double tick_start = CpuClock::now();
  const int64_t end = std::min(next_ms_ + 40, total_ms_ + 1);
  for (int64_t ms = next_ms_; ms < end; ++ms) {
    handle_events(ms);
    if (ms % 40 == 0) control_tick(ms, external);
    machine_.step(command_, 0.001, &scene_.world);
    ring_[(ms + 1) % kRing] = {machine_.base_pose(), machine_.front_pose(), machine_.state()};
    if (ms % 100 == 0) {
      const double t0 = CpuClock::now();
      recorder_.flush(ns(ms) > 200 * kMs ? ns(ms) - 200 * kMs : 0);  // no message arrives later than 200 ms
      result_.times.recording += seconds_since(t0);
    }
  }
  next_ms_ = end;
  const StageTimes& t = result_.times;
  const double timed = (t.lidar - before.lidar) + (t.cameras - before.cameras) + (t.bev - before.bev) +
                       (t.recording - before.recording);
  result_.times.world += std::max(0.0, seconds_since(tick_start) - timed);
}

void Session::Run::take(std::vector<SimMessage>* out) {
  const uint64_t now = ns(next_ms_);
  auto it = tapped_.begin();
  for (; it != tapped_.end() && it->first <= now; ++it) out->push_back(std::move(it->second));
  tapped_.erase(tapped_.begin(), it);
}

SequenceResult Session::Run::finish() {
  if (finished_) return result_;
  finished_ = true;
  const double t0 = CpuClock::now();
  std::map<std::string, std::string> meta = {
      {"scenario", result_.scenario},
      {"seed", std::to_string(opts_.seed)},
      {"simulator", kSimulatorVersion},
      {"preset", preset_.name},
      {"sequence", std::to_string(index_)},
      {"duration_s", format_number("%.3f", opts_.duration_s)},
      {"start_time_ns", std::to_string(result_.start_ns)},
      {"outage", result_.outage.empty() ? "none" : result_.outage},
      {"missing_calibration", result_.missing_calibration.empty() ? "none" : result_.missing_calibration},
      {"dump_target", scene_.scenario == Scenario::Loading ? scene_.world.dump_name : "none"},
  };
  result_.loading_cycles = operator_.cycles();
  result_.dumped_m3 = machine_.state().dumped_on_target;
  result_.tunnel_progress_m = operator_.progress();
  result_.tunnel_length_m = scene_.world.tunnel.length();
  meta["outcome"] = scene_.scenario == Scenario::Loading
                        ? "cycles=" + std::to_string(result_.loading_cycles) + " dumped_m3=" + format_number("%.2f", result_.dumped_m3)
                        : "progress_m=" + format_number("%.1f", result_.tunnel_progress_m) + " of " + format_number("%.1f", result_.tunnel_length_m);
  recorder_.write_metadata("sensvla", meta);
  recorder_.close();
  result_.times.recording += seconds_since(t0);
  result_.messages = recorder_.messages();
  result_.suppressed = recorder_.suppressed();
  result_.bytes = recorder_.bytes();
  result_.sim_seconds = done() ? opts_.duration_s : next_ms_ * 1e-3;
  return result_;
}

void Session::Run::control_tick(int64_t ms, const io::msg::LoaderCommand* external) {
  const Command expert = operator_.act(machine_, scene_.world, ms * 1e-3, 0.04);
  expert_.header = header(ns(ms), "base_link");
  expert_.vx = expert.vx, expert_.articulation = expert.articulation;
  expert_.boom_rate = expert.boom_rate, expert_.bucket_rate = expert.bucket_rate;
  command_ = expert;
  if (external) {
    const double values[4] = {external->vx, external->articulation, external->boom_rate, external->bucket_rate};
    const char* names[4] = {"vx", "articulation", "boom_rate", "bucket_rate"};
    for (int i = 0; i < 4; ++i)
      if (!std::isfinite(values[i]))
        throw_bad_input(std::string("external command at t=") + format_number("%.3f", ms * 1e-3) + " s: " + names[i] +
                        " is not finite");
    command_ = {values[0], values[1], values[2], values[3]};
  }
  machine_.interact(scene_.world, 0.04);
  update_truth(ms);
  io::msg::LoaderCommand c;
  c.header = header(ns(ms), "base_link");
  c.vx = command_.vx, c.articulation = command_.articulation;
  c.boom_rate = command_.boom_rate, c.bucket_rate = command_.bucket_rate;
  emit(kCommand, clocks_[kCommand], ns(ms), ns(ms), c);
  if (std::string p = operator_.prompt(); p != prompt_) {
    prompt_ = std::move(p);
    emit(kPrompt, clocks_[kPrompt], ns(ms), ns(ms), io::msg::String{prompt_});
  }
}

void Session::Run::update_truth(int64_t ms) {
  track_bucket(ms);
  track_contact(ms);
  track_tunnel(ms);
}

void Session::Run::add_event(int64_t ms, const char* kind, const std::string& fields) {
  SimEvent e;
  e.kind = kind, e.t = ms * 1e-3;
  e.json = std::string("{\"event\":\"") + kind + "\",\"t\":" + format_number("%.3f", e.t) +
           (fields.empty() ? "" : "," + fields) + "}";
  // Ground truth: logged at the tick, never dropped; only a tapped session records it.
  if (tap_) record(kEvents, ns(ms), ns(ms), io::msg::String{e.json});
  truth_.events.push_back(std::move(e));
}

// fill: the load crosses half the capacity upwards. dump: a pour ends (the
// first tick that pours nothing after ticks that did), with what it poured
// and whether most of it landed on the target.
void Session::Run::track_bucket(int64_t ms) {
  const MachineState& s = machine_.state();
  const double half = 0.5 * machine_.params().capacity;
  if (truth_.last_fill < half && s.fill >= half) add_event(ms, "fill", "\"m3\":" + format_number("%.3f", s.fill));
  const double poured = s.dumped - truth_.last_dumped;
  if (poured > 0) {
    truth_.pour_m3 += poured;
    truth_.pour_on_target_m3 += s.dumped_on_target - truth_.last_on_target;
  } else if (truth_.pour_m3 > 0) {
    const bool on_target = truth_.pour_on_target_m3 >= 0.5 * truth_.pour_m3;
    add_event(ms, "dump", "\"m3\":" + format_number("%.3f", truth_.pour_m3) + ",\"on_target\":" +
                              (on_target ? "true" : "false") + ",\"on_target_m3\":" +
                              format_number("%.3f", truth_.pour_on_target_m3));
    truth_.pour_m3 = truth_.pour_on_target_m3 = 0;
  }
  truth_.last_fill = s.fill, truth_.last_dumped = s.dumped, truth_.last_on_target = s.dumped_on_target;
}

// A footprint corner on a wall, the dump target or a rock, or out of the
// tunnel corridor (the recordings' `collision`); an onset is counted once.
void Session::Run::track_contact(int64_t ms) {
  const World& w = scene_.world;
  const auto corners = machine_.footprint();
  const char* with = nullptr;
  for (const auto& c : corners) {
    if (w.underground) {
      if (!w.tunnel.inside(c[0], c[1], 0)) with = "tunnel_wall";
      continue;
    }
    double ground, top;
    Material cls;
    w.classify(c[0], c[1], -1, &ground, &top, &cls);
    if (is_obstacle(cls)) with = material_name(cls);
  }
  result_.collision |= with != nullptr;
  if (with && !truth_.in_contact) {
    ++truth_.collisions;
    add_event(ms, "collision", std::string("\"with\":\"") + with + "\"");
  }
  truth_.in_contact = with != nullptr;
  const Quad rear{corners[0], corners[1], corners[2], corners[3]}, front{corners[4], corners[5], corners[6], corners[7]};
  truth_.min_clearance = std::min({truth_.min_clearance, clearance(rear), clearance(front)});
}

// Distance of one body's outline to the obstacles, where it is below the
// minimum so far (else anything not below it): underground the corridor
// walls at points every 0.25 m along the outline, on the surface the boxes,
// posts and rocks as the BEV layer draws them (rocks as discs of their radius).
double Session::Run::clearance(const Quad& body) const {
  const World& w = scene_.world;
  double best = std::numeric_limits<double>::infinity();
  if (w.underground) {
    for (int i = 0; i < 4; ++i) {
      const Point2& a = body[i];
      const Point2& b = body[(i + 1) % 4];
      const int n = std::max(1, static_cast<int>(std::ceil(std::hypot(b[0] - a[0], b[1] - a[1]) / 0.25)));
      for (int k = 0; k < n; ++k) {
        const double f = static_cast<double>(k) / n, x = a[0] + f * (b[0] - a[0]), y = a[1] + f * (b[1] - a[1]);
        const int seg = w.tunnel.locate(x, y, truth_.segment);
        double s, u;
        if (seg >= 0) w.tunnel.to_centreline(x, y, seg, &s, &u);
        best = std::min(best, seg < 0 ? 0.0 : std::max(0.0, w.tunnel.segments()[seg].half_width - std::abs(u)));
      }
    }
    return best;
  }
  // Objects whose bounding circle is further than the closest distance so
  // far cannot lower the minimum: skipped, so a tick costs a few circles.
  const Point2 mid{0.25 * (body[0][0] + body[1][0] + body[2][0] + body[3][0]),
                   0.25 * (body[0][1] + body[1][1] + body[2][1] + body[3][1])};
  const double reach = std::hypot(body[0][0] - mid[0], body[0][1] - mid[1]);  // a rectangle: every corner alike
  auto far = [&](double x, double y, double r) {
    return std::hypot(x - mid[0], y - mid[1]) - r - reach > std::min(best, truth_.min_clearance);
  };
  for (const Box& box : w.boxes) {
    if (!is_obstacle(box.material) || far(box.centre.x, box.centre.y, std::hypot(box.half.x, box.half.y))) continue;
    const double c = std::cos(box.yaw), s = std::sin(box.yaw);
    Quad q;
    const double lx[4] = {-box.half.x, box.half.x, box.half.x, -box.half.x}, ly[4] = {-box.half.y, -box.half.y, box.half.y, box.half.y};
    for (int i = 0; i < 4; ++i) q[i] = {box.centre.x + c * lx[i] - s * ly[i], box.centre.y + s * lx[i] + c * ly[i]};
    best = std::min(best, quad_distance(body, q));
  }
  for (const Cylinder& cy : w.cylinders)
    if (is_obstacle(cy.material) && !far(cy.x, cy.y, cy.radius)) best = std::min(best, disc_distance({cy.x, cy.y}, cy.radius, body));
  for (const Sphere& sp : w.spheres)
    if (is_obstacle(sp.material) && !far(sp.centre.x, sp.centre.y, sp.radius))
      best = std::min(best, disc_distance({sp.centre.x, sp.centre.y}, sp.radius, body));
  return best;
}

// Progress: the base's arc length on the centreline (past either end, along
// the end segment's line); the exit once it is within the exit margin.
void Session::Run::track_tunnel(int64_t ms) {
  if (!scene_.world.underground) return;
  const Tunnel& tunnel = scene_.world.tunnel;
  if (tunnel.segments().empty()) return;
  const MachineState& s = machine_.state();
  const int seg = tunnel.locate(s.x, s.y, truth_.segment);
  if (seg >= 0) truth_.segment = seg;
  double along, u;
  tunnel.to_centreline(s.x, s.y, truth_.segment, &along, &u);
  truth_.progress = std::max(truth_.progress, clamp(along, 0.0, tunnel.length()));
  if (!truth_.exited && along >= tunnel.length() - kTunnelExitMarginM) {
    truth_.exited = true;
    add_event(ms, "tunnel_exit", "\"progress_m\":" + format_number("%.2f", along));
  }
}

void Session::Run::handle_events(int64_t ms) {
  for (int which = 0; which < 2; ++which) {
    StreamClock& c = clocks_[which ? kLidarRear : kLidarFront];
    const int64_t sweep_ms = std::llround(1000.0 / preset_.lidar_front.rate_hz);
    if (ms == c.next_ms + sweep_ms) {
      record_lidar(which, c.next_ms);
      if (which == 0 && opts_.write_bev) record_bev(c.next_ms);
      c.advance();
    }
  }
  for (int which = 0; which < 2; ++which) {
    StreamClock& c = clocks_[which ? kCameraRear : kCameraFront];
    if (ms == c.next_ms) record_camera(which, ms), c.advance();
  }
  // The small streams are not timed: they are due on most steps, and two
  // clock reads (system calls) per due step would cost about a third of
  // what they measure. Their time counts as the world step's.
  for (int which = 0; which < 3; ++which) {
    StreamClock& c = clocks_[kImuFront + which];
    if (ms == c.next_ms) record_imu(which, ms), c.advance();
  }
  for (int topic : {kOdom, kJoints, kInfoFront, kInfoRear}) {
    if (ms == clocks_[topic].next_ms) record_state(topic, ms), clocks_[topic].advance();
  }
}

void Session::Run::record_static() {
  io::msg::TFMessage tf;
  auto add = [&](const std::string& frame, const Pose& p) {
    if (frame == missing_tf_) return;
    tf.transforms.push_back({header(ns(0), "base_link"), frame, to_transform(p)});
  };
  add("lidar_front", mount_pose(preset_.lidar_front.mount));
  add("lidar_rear", mount_pose(preset_.lidar_rear.mount));
  add("camera_front", camera_mount_pose(preset_.camera_front.mount));
  add("camera_rear", camera_mount_pose(preset_.camera_rear.mount));
  add("imu_front", mount_pose(preset_.imu_front));  // at articulation 0; see docs/sim.md
  add("imu_rear", mount_pose(preset_.imu_rear));
  add("imu_cab", mount_pose(preset_.imu_cab));
  record(kTfStatic, ns(0), ns(0), tf);
}

void Session::Run::record_lidar(int which, int64_t start_ms) {
  const LidarSpec& spec = which ? preset_.lidar_rear : preset_.lidar_front;
  const Pose mount = mount_pose(spec.mount);
  auto pose_at = [&](double dt) {
    const double ms = start_ms + dt * 1000;
    const int64_t a = static_cast<int64_t>(std::floor(ms));
    return lerp(at(a).base, at(a + 1).base, ms - a) * mount;
  };
  auto t0 = CpuClock::now();
  lidar_sweep(spec, scene_.world, pose_at, 0, lidar_rng_[which], &points_);
  split(&t0, &result_.times.lidar);
  io::msg::PointCloud2 cloud = io::make_point_cloud(
      {{"x"}, {"y"}, {"z"}, {"intensity"}, {"t"}, {"ring", io::msg::PointField::UINT16}},
      static_cast<uint32_t>(points_.size()));
  cloud.header = header(ns(start_ms), which ? "lidar_rear" : "lidar_front");
  // Through locals: a byte copy may alias the vectors' members.
  uint8_t* dst = cloud.data.data();
  const size_t step = cloud.point_step;
  for (const LidarPoint* p = points_.data(), *end = p + points_.size(); p != end; ++p, dst += step) {
    std::memcpy(dst, &p->x, 5 * sizeof(float));
    std::memcpy(dst + 20, &p->ring, sizeof(uint16_t));
  }
  const uint64_t end = ns(start_ms) + static_cast<uint64_t>(1e9 / spec.rate_hz);
  emit(which ? kLidarRear : kLidarFront, clocks_[which ? kLidarRear : kLidarFront], ns(start_ms), end, cloud);
  result_.times.recording += seconds_since(t0);
}


// BEV ground truth (docs/sim.md): 16SC2, row = y cell, column = x cell of
// the lidar_front frame at the sweep stamp; channel 0 the ground height (z
// in lidar_front) in mm, channel 1 the class id (Material) + 8 x occupancy
// (something > 0.3 m above the bare ground). A third of the bytes of three
// float32 channels: recording them was ~8 % of a loading sequence's CPU.
void Session::Run::record_bev(int64_t start_ms) {
  auto t0 = CpuClock::now();
  const BevSpec& b = preset_.bev;
  const int nx = static_cast<int>(std::lround((b.x_max - b.x_min) / b.resolution));
  const int ny = static_cast<int>(std::lround((b.y_max - b.y_min) / b.resolution));
  const Pose world_from_lidar = at(start_ms).base * mount_pose(preset_.lidar_front.mount);
  const Pose lidar_from_world = world_from_lidar.inverse();
  io::msg::Image img;
  img.header = header(ns(start_ms), "lidar_front");
  img.height = static_cast<uint32_t>(ny), img.width = static_cast<uint32_t>(nx);
  img.encoding = "16SC2", img.step = static_cast<uint32_t>(nx * 4);
  img.data.resize(static_cast<size_t>(ny) * img.step);
  // Stored as the host's int16 (little endian, as the message says; the
  // recorder's point clouds assume the same). Not byte by byte through
  // uint8_t*: such a store may alias the row buffers, so every cell
  // reloaded them (BEV +0.4 ms per simulated second).
  int16_t* out = reinterpret_cast<int16_t*>(img.data.data());
  // Cell centres in the world step by the lidar's x and y axes; the ground
  // height in the lidar frame is the third row of lidar_from_world.
  const Vec3 ex = world_from_lidar.R.column(0), ey = world_from_lidar.R.column(1);
  const Vec3 row_z{lidar_from_world.R.m[2][0], lidar_from_world.R.m[2][1], lidar_from_world.R.m[2][2]};
  const double tz = lidar_from_world.t.z;
  std::vector<double> px(nx), py(nx), ground(nx), top(nx);
  std::vector<Material> cls(nx);
  for (int iy = 0; iy < ny; ++iy) {
    const double ly = b.y_min + (iy + 0.5) * b.resolution;
    for (int ix = 0; ix < nx; ++ix) {
      const double lx = b.x_min + (ix + 0.5) * b.resolution;
      px[ix] = world_from_lidar.t.x + lx * ex.x + ly * ey.x, py[ix] = world_from_lidar.t.y + lx * ex.y + ly * ey.y;
    }
    scene_.world.classify_many(nx, px.data(), py.data(), ground.data(), top.data(), cls.data());
    for (int ix = 0; ix < nx; ++ix, out += 2) {
      const double z_mm = std::min(std::max(1000 * (row_z.x * px[ix] + row_z.y * py[ix] + row_z.z * ground[ix] + tz), -32767.0), 32767.0);
      // Rounded half away from zero as lround() does, without the libm call.
      out[0] = static_cast<int16_t>(z_mm + (z_mm < 0 ? -0.5 : 0.5));
      out[1] = static_cast<int16_t>(static_cast<int>(cls[ix]) + (top[ix] - ground[ix] > 0.3 ? 8 : 0));
    }
  }
  split(&t0, &result_.times.bev);
  emit(kBev, clocks_[kBev], ns(start_ms), ns(start_ms), img);
  result_.times.recording += seconds_since(t0);
}

// Headlights and work lights on the cab, dim reversing lights at the rear
// (underground the rear view is much darker than the front).
std::vector<Spot> Session::Run::lights(const Snapshot& s) const {
  if (!scene_.world.underground) return {};
  std::vector<Spot> out;
  const Vec3 fwd = s.base.rotate(normalized({1, 0, -0.15})), back = s.base.rotate(normalized({-1, 0, -0.2}));
  for (double side : {-0.8, 0.8}) {
    out.push_back({s.base.apply({0.0, side, 3.1}), fwd, std::cos(0.75), 12});
    out.push_back({s.front.apply({1.8, side * 1.2, 2.0}), s.front.rotate(normalized({1, 0, -0.1})), std::cos(0.6), 6});
    out.push_back({s.base.apply({-3.3, side, 2.2}), back, std::cos(0.6), 2.5});
  }
  return out;
}

namespace {

// Camera labels (docs/sim.md "Camera labels"): 16UC2, the camera's pixel
// grid; channel 0 the class id (Material, 0 = nothing hit), channel 1 the
// depth (optical z) in cm, rounded, saturating at 65535 (655 m; rays end
// at 400 m), 0 where nothing was hit. Host (little-endian) uint16.
io::msg::Image label_image(const CameraLabels& l, const io::msg::Header& h) {
  io::msg::Image img;
  img.header = h;
  img.height = static_cast<uint32_t>(l.height), img.width = static_cast<uint32_t>(l.width);
  img.encoding = "16UC2", img.step = static_cast<uint32_t>(l.width * 4);
  img.data.resize(static_cast<size_t>(l.height) * img.step);
  std::vector<uint16_t> px(2 * l.cls.size());
  for (size_t i = 0; i < l.cls.size(); ++i) {
    px[2 * i] = l.cls[i];
    px[2 * i + 1] = static_cast<uint16_t>(std::min(65535.0, std::max(0.0, std::round(100.0 * l.depth[i]))));
  }
  std::memcpy(img.data.data(), px.data(), img.data.size());
  return img;
}

}  // namespace

void Session::Run::record_camera(int which, int64_t ms) {
  auto t0 = CpuClock::now();
  CameraSpec spec = which ? preset_.camera_rear : preset_.camera_front;
  if (scene_.world.underground) spec.gain *= 1.5;  // more gain in the dark, and more noise
  const Snapshot& s = at(ms);
  render_camera(spec, s.base * camera_mount_pose(spec.mount), scene_.world, lights(s), 0, camera_rng_[which], &pixels_,
                nullptr, true, opts_.camera_labels ? &labels_ : nullptr);
  io::msg::CompressedImage img;
  img.header = header(ns(ms), which ? "camera_rear" : "camera_front");
  img.format = "jpeg";
  img.data = io::encode_jpeg(pixels_.data(), spec.width, spec.height, spec.jpeg_quality);
  split(&t0, &result_.times.cameras);
  emit(which ? kCameraRear : kCameraFront, clocks_[which ? kCameraRear : kCameraFront], ns(ms), ns(ms), img);
  // Ground truth: logged at the frame's stamp, never dropped, no outage
  // (a frame the transport lost still has its labels; readers pair by stamp).
  if (opts_.camera_labels) record(which ? kLabelsRear : kLabelsFront, ns(ms), ns(ms), label_image(labels_, img.header));
  result_.times.recording += seconds_since(t0);
}

void Session::Run::record_imu(int which, int64_t ms) {
  const Mount& m = which == 0 ? preset_.imu_front : which == 1 ? preset_.imu_rear : preset_.imu_cab;
  const Pose mount = mount_pose(m);
  auto pose = [&](int64_t t) { return (which == 0 ? at(t).front : at(t).base) * mount; };
  const int64_t h = 10;  // ms: second differences over the IMU period, not the 1 ms step
  const ImuReading r = imu_read(preset_.imu, pose(ms - 2 * h), pose(ms - h), pose(ms), h * 1e-3,
                                at(ms).state.speed, ms * 1e-3, imu_bias_[which], imu_rng_[which]);
  static const char* frames[3] = {"imu_front", "imu_rear", "imu_cab"};
  io::msg::Imu imu;
  imu.header = header(ns(ms), frames[which]);
  imu.orientation_covariance[0] = -1;  // no orientation estimate
  imu.angular_velocity = {r.gyro.x, r.gyro.y, r.gyro.z};
  imu.linear_acceleration = {r.accel.x, r.accel.y, r.accel.z};
  for (int i = 0; i < 3; ++i) {
    imu.angular_velocity_covariance[i * 4] = preset_.imu.gyro_noise * preset_.imu.gyro_noise;
    imu.linear_acceleration_covariance[i * 4] = preset_.imu.accel_noise * preset_.imu.accel_noise;
  }
  emit(kImuFront + which, clocks_[kImuFront + which], ns(ms), ns(ms), imu);
}

void Session::Run::record_state(int topic, int64_t ms) {
  const Snapshot& s = at(ms);
  if (topic == kOdom) {
    io::msg::Odometry o;
    o.header = header(ns(ms), "odom");
    o.child_frame_id = "base_link";
    const Quat q = to_quat(s.base.R);
    o.pose.pose = {{s.base.t.x, s.base.t.y, s.base.t.z}, {q.x, q.y, q.z, q.w}};
    o.twist.twist.linear = {s.state.speed, s.state.lateral, 0};
    o.twist.twist.angular = {0, 0, s.state.yaw_rate};
    for (int i = 0; i < 6; ++i) o.pose.covariance[i * 7] = 1e-4, o.twist.covariance[i * 7] = 1e-4;
    emit(kOdom, clocks_[kOdom], ns(ms), ns(ms), o);
  } else if (topic == kJoints) {
    io::msg::JointState j;
    j.header = header(ns(ms), "base_link");
    j.name = {"articulation", "boom", "bucket"};
    j.position = {s.state.articulation, s.state.boom, s.state.bucket};
    j.velocity = {s.state.articulation_rate, s.state.boom_rate, s.state.bucket_rate};
    emit(kJoints, clocks_[kJoints], ns(ms), ns(ms), j);
  } else {
    const int which = topic == kInfoRear;
    const std::string camera = which ? "camera_rear" : "camera_front";
    if (camera == missing_info_) return;
    const Intrinsics k = camera_intrinsics(which ? preset_.camera_rear : preset_.camera_front);
    io::msg::CameraInfo info;
    info.header = header(ns(ms), camera);
    info.width = static_cast<uint32_t>(k.width), info.height = static_cast<uint32_t>(k.height);
    info.distortion_model = "plumb_bob";
    info.d = {0, 0, 0, 0, 0};
    info.k = {k.fx, 0, k.cx, 0, k.fy, k.cy, 0, 0, 1};
    info.r = {1, 0, 0, 0, 1, 0, 0, 0, 1};
    info.p = {k.fx, 0, k.cx, 0, 0, k.fy, k.cy, 0, 0, 0, 1, 0};
    emit(topic, clocks_[topic], ns(ms), ns(ms), info);
  }
}


Session::Session(const SimOptions& options, int index, const SessionOptions& session) {
  validate(options);
  run_ = std::make_unique<Run>(options, index, session);
}
Session::~Session() = default;

uint64_t Session::start_ns() const { return run_->ns(0); }
uint64_t Session::now_ns() const { return run_->ns(run_->next_ms()); }
double Session::time_s() const { return run_->next_ms() * 1e-3; }
bool Session::done() const { return run_->done(); }
void Session::step(const io::msg::LoaderCommand* external) { run_->step(external); }
void Session::take_messages(std::vector<SimMessage>* out) { run_->take(out); }
const Machine& Session::machine() const { return run_->machine(); }
const Scene& Session::scene() const { return run_->scene(); }
const Operator& Session::expert() const { return run_->expert(); }
io::msg::LoaderCommand Session::expert_command() const { return run_->expert_command(); }
const std::vector<SimEvent>& Session::events() const { return run_->truth().events; }
int Session::collisions() const { return run_->truth().collisions; }
double Session::min_clearance_m() const { return run_->truth().min_clearance; }
double Session::tunnel_progress_m() const { return run_->truth().progress; }
SequenceResult Session::finish() { return run_->finish(); }

}  // namespace sensvla::sim
