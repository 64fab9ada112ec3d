// sensvla.sim.WheelLoaderEnv's native half: one simulated episode stepped a
// control tick (40 ms, 25 Hz) at a time through sim::Session, its tapped
// sensor messages filed into a data::LiveRecording and the observation built
// by policy::LiveObservationBuilder — the dataset's own assembly, so the
// environment serves what a recorded sample at the same tick holds.
//
// reset drives the scripted operator until an observation can be built (the
// history needs L x stride ticks first); step moves the machine with the four
// LoaderCommand fields (vx m/s, articulation rad, boom_rate rad/s,
// bucket_rate rad/s). When a tick cannot support an observation (an outage
// with faults on), the last one is kept and `stale` says why.
//
// Observation arrays: front, rear [H, W, 3] uint8 (zeros when the view is
// missing), points [N, 5] float32, state [20], history [L, 20] float32,
// prompt str.
#include <cstring>

#include "core/config.h"
#include "data/live_recording.h"
#include "policy/live_observation.h"
#include "python/bindings.h"
#include "sim/presets.h"
#include "sim/recorder.h"
#include "sim/session.h"
#include "sim/simulator.h"

namespace sensvla::python {
namespace {

struct EnvOptions {
  std::string scenario = "loading", preset = "demo";
  bool faults = false, with_lidar = true;
  double duration_s = 60;
  int view_width = 0, view_height = 0;
};

class NativeEnv {
 public:
  explicit NativeEnv(EnvOptions o) : o_(std::move(o)) {}

  void reset(uint64_t seed) {
    sim::SimOptions so;
    so.preset = sim::preset_by_name(o_.preset);
    so.scenario = o_.scenario;
    so.duration_s = o_.duration_s;
    so.seed = seed;
    so.faults = o_.faults;
    sim::SessionOptions session;
    session.tap = true;
    session_ = std::make_unique<sim::Session>(so, 0, session);
    live_ = std::make_unique<data::LiveRecording>("env", o_.scenario);
    builder_ = std::make_unique<policy::LiveObservationBuilder>(config_, policy::ViewSize{o_.view_width, o_.view_height},
                                                                o_.with_lidar);
    events_seen_ = 0;
    deliver();
    while (!observe()) {
      if (session_->done()) throw_bad_input("WheelLoaderEnv: duration " + std::to_string(o_.duration_s) +
                                            " s ends before the first observation (" + stale_ + ")");
      session_->step(nullptr);
      deliver();
    }
  }

  void step(double vx, double articulation, double boom_rate, double bucket_rate) {
    if (!session_) throw_bad_input("WheelLoaderEnv.step before reset");
    if (session_->done()) throw_bad_input("WheelLoaderEnv.step after the episode ended (call reset)");
    io::msg::LoaderCommand c;
    c.vx = vx;
    c.articulation = articulation;
    c.boom_rate = boom_rate;
    c.bucket_rate = bucket_rate;
    session_->step(&c);
    deliver();
    live_->prune(data::LiveRecording::horizon(config_, static_cast<int64_t>(session_->now_ns())));
    observe();
  }

  const policy::Observation& observation() const { return obs_; }
  const sim::Session& session() const { return *session_; }
  const std::string& stale() const { return stale_; }
  std::vector<sim::SimEvent> new_events() {
    const auto& all = session_->events();
    std::vector<sim::SimEvent> out(all.begin() + static_cast<std::ptrdiff_t>(events_seen_), all.end());
    events_seen_ = all.size();
    return out;
  }

 private:
  // Files the messages that arrived by now (sensor streams only: the
  // command, BEV labels and events are the simulator's, not a sensor's).
  void deliver() {
    inbox_.clear();
    session_->take_messages(&inbox_);
    for (auto& m : inbox_) {
      if (m.topic == sim::kCommand || m.topic == sim::kBev || m.topic >= sim::kTopicCount) continue;
      live_->add(sim::topic_name(m.topic), m.log_ns, m.data);
    }
  }

  bool observe() {
    std::string why;
    const bool ok = builder_->build(*live_, static_cast<int64_t>(session_->now_ns()), &obs_, &why);
    stale_ = ok ? "" : why;
    return ok;
  }

  EnvOptions o_;
  DataConfig config_;
  std::unique_ptr<sim::Session> session_;
  std::unique_ptr<data::LiveRecording> live_;
  std::unique_ptr<policy::LiveObservationBuilder> builder_;
  std::vector<sim::SimMessage> inbox_;
  policy::Observation obs_;
  std::string stale_;
  size_t events_seen_ = 0;
};

py::array_t<uint8_t> view_array(const std::optional<policy::RgbImage>& img, int64_t h, int64_t w) {
  py::array_t<uint8_t> a({h, w, int64_t{3}});
  std::memset(a.mutable_data(), 0, static_cast<size_t>(a.size()));
  if (img && img->height == h && img->width == w) std::memcpy(a.mutable_data(), img->pixels.data(), img->pixels.size());
  return a;
}

py::dict observation_dict(const NativeEnv& env) {
  const policy::Observation& o = env.observation();
  py::dict d;
  const auto& ref = o.front ? o.front : o.rear;
  const int64_t h = ref ? ref->height : 0, w = ref ? ref->width : 0;
  d["front"] = view_array(o.front, h, w);
  d["rear"] = view_array(o.rear, h, w);
  py::array_t<float> points({static_cast<int64_t>(o.points.size() / 5), int64_t{5}});
  std::memcpy(points.mutable_data(), o.points.data(), o.points.size() * sizeof(float));
  d["points"] = points;
  py::array_t<float> state({int64_t{kStateDim}});
  std::memcpy(state.mutable_data(), o.state.data(), sizeof(float) * kStateDim);
  d["state"] = state;
  py::array_t<float> history({static_cast<int64_t>(o.history.size()), int64_t{kStateDim}});
  for (size_t k = 0; k < o.history.size(); ++k)
    std::memcpy(history.mutable_data() + k * kStateDim, o.history[k].data(), sizeof(float) * kStateDim);
  d["history"] = history;
  d["prompt"] = o.prompt;
  return d;
}

py::dict info_dict(NativeEnv& env) {
  const sim::Session& s = env.session();
  py::dict d;
  const io::msg::LoaderCommand e = s.expert_command();
  d["expert"] = std::vector<double>{e.vx, e.articulation, e.boom_rate, e.bucket_rate};
  py::list events;
  for (const auto& ev : env.new_events()) events.append(py::make_tuple(ev.kind, ev.t, ev.json));
  d["events"] = events;
  d["time_s"] = s.time_s();
  d["collisions"] = s.collisions();
  d["min_clearance_m"] = s.min_clearance_m();
  d["tunnel_progress_m"] = s.tunnel_progress_m();
  d["done"] = s.done();
  d["stale"] = env.stale();
  const auto& m = s.machine().state();
  d["pose"] = std::vector<double>{m.x, m.y, m.yaw};
  d["phase"] = sim::phase_name(s.expert().phase());
  return d;
}

}  // namespace

void bind_env(py::module_& m) {
  // The machine's command range (sim/machine.h MachineParams): the action space.
  m.def("command_limits", [] {
    const sim::MachineParams p;
    py::dict d;
    d["low"] = std::vector<double>{-p.max_reverse, -p.max_articulation, -p.boom_max_rate, -p.bucket_max_rate};
    d["high"] = std::vector<double>{p.max_speed, p.max_articulation, p.boom_max_rate, p.bucket_max_rate};
    return d;
  });
  py::class_<NativeEnv>(m, "NativeEnv")
      .def(py::init([](const std::string& scenario, const std::string& preset, bool faults, double duration_s,
                       bool with_lidar, int view_width, int view_height) {
             return std::make_unique<NativeEnv>(
                 EnvOptions{scenario, preset, faults, with_lidar, duration_s, view_width, view_height});
           }),
           py::arg("scenario") = "loading", py::arg("preset") = "demo", py::arg("faults") = false,
           py::arg("duration_s") = 60.0, py::arg("with_lidar") = true, py::arg("view_width") = 0,
           py::arg("view_height") = 0)
      .def("reset", [](NativeEnv& e, uint64_t seed) {
        { py::gil_scoped_release r; e.reset(seed); }
        return py::make_tuple(observation_dict(e), info_dict(e));
      })
      .def("step", [](NativeEnv& e, double vx, double art, double boom, double bucket) {
        { py::gil_scoped_release r; e.step(vx, art, boom, bucket); }
        return py::make_tuple(observation_dict(e), info_dict(e));
      });
}

}  // namespace sensvla::python
