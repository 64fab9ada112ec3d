// VizSession and `sensvla viz` on hand-built recordings (tests/data
// fixtures: the machine drives a known circle, so the true 2 s path is known
// in closed form) with tiny random checkpoints: the picture's green path
// ends where the circle says, the camera panels hold the views resized as
// the checkpoint's trainer resized them, sequence traces follow the
// recorded commands, and bad input fails with exit 2, one line, and no PNG.
#include <gtest/gtest.h>
#include <torch/torch.h>

#include <cmath>
#include <filesystem>
#include <nlohmann/json.hpp>

#include "data/assembler.h"
#include "data/dataset.h"
#include "data/transforms.h"
#include "data_test_util.h"
#include "eval/metrics.h"
#include "policy/observation.h"
#include "eval/qualitative.h"
#include "io/image_codec.h"
#include "policy/checkpoint.h"
#include "policy/model.h"
#include "policy_test_util.h"
#include "test_util.h"

namespace sensvla::eval {
namespace {

namespace fs = std::filesystem;
using sensvla::testing::error_of;
using sensvla::testing::run;

constexpr double kSpeed[] = {1.0, 2.0, 3.0};
constexpr double kYawRate = 0.3;  // Fixture default

class VizTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    torch::set_num_threads(1);
    root_ = new sensvla::testing::TempDir();
    data_ = root_->path() + "/data";
    fs::create_directories(data_);
    for (int i = 0; i < 3; ++i) {
      sensvla::testing::Fixture f;
      f.duration_s = 4.6;  // 15 kept ticks each
      f.speed = kSpeed[i];
      f.scenario = i == 1 ? "driving" : "loading";
      sensvla::testing::write_fixture(data_ + "/seq_" + std::to_string(i) + ".mcap", f);
    }
    split_ = root_->path() + "/split.json";
    sensvla::testing::write_bytes(split_, R"({"train": ["seq_0", "seq_1"], "val": ["seq_2"]})");
    config_ = policy::testing::tiny_config(policy::testing::write_tiny_vlm(root_->path()));
    data::DatasetOptions dopt;
    dopt.dir = data_;
    dopt.config = config_.data;
    dopt.split_file = split_;
    dopt.quiet = true;
    stats_ = data::Dataset(dopt).compute_stats();
    auto baseline = policy::build_policy_model(config_, policy::ModelKind::Baseline, torch::kCPU);
    policy::save_policy_checkpoint(baseline, stats_, checkpoint("baseline"), trained_at_64x48());
  }
  static void TearDownTestSuite() { delete root_; }

  // The fixtures' 16 x 12 views are below the ViT's 32-pixel minimum: "trained" at 64 x 48.
  static policy::SaveOptions trained_at_64x48() {
    policy::SaveOptions so;
    so.extra = {{"trainer", {{"image_width", 64}, {"image_height", 48}}}};
    return so;
  }
  static std::string checkpoint(const std::string& name) { return root_->path() + "/" + name; }
  static VizOptions options(const std::string& model = "baseline") {
    VizOptions o;
    o.checkpoint_dir = checkpoint(model);
    o.data_dir = data_;
    o.split_file = split_;
    return o;
  }
  // base_link position after `tau` seconds on the fixture's circle, in base_link at the start.
  static std::array<double, 2> circle(double speed, double tau) {
    const double r = speed / kYawRate, a = kYawRate * tau;
    return {r * std::sin(a), r * (1 - std::cos(a))};
  }
  static std::string viz(const std::string& args) {
    return sensvla::testing::sensvla_binary() + " viz --checkpoint " + checkpoint("baseline") + " --data " + data_ +
           " --split " + split_ + " " + args;
  }

  static sensvla::testing::TempDir* root_;
  static std::string data_, split_;
  static Config config_;
  static NormStats stats_;
};
sensvla::testing::TempDir* VizTest::root_ = nullptr;
std::string VizTest::data_, VizTest::split_;
Config VizTest::config_;
NormStats VizTest::stats_;

// Canvas pixel (column, row) of a lidar_front point under a rendered layout.
std::pair<int, int> bev_pixel(const SampleLayout& l, const BevStyle& s, double x, double y) {
  return {l.bev_x + static_cast<int>(std::floor((s.y_max - y) * s.pixels_per_metre)),
          l.bev_y + static_cast<int>(std::floor((s.x_max - x) * s.pixels_per_metre))};
}

bool green_near(const viz::Canvas& c, int x, int y) {
  for (int dy = -1; dy <= 1; ++dy)
    for (int dx = -1; dx <= 1; ++dx)
      if (c.pixel(x + dx, y + dy) == kTruthColor) return true;
  return false;
}

TEST_F(VizTest, SampleSceneFollowsTheRecordingAndThePictureShowsIt) {
  VizSession session(options());
  EXPECT_EQ(session.model(), "baseline");
  const auto& seq2 = session.dataset().sequences()[2];
  ASSERT_EQ(seq2.name, "seq_2");
  const int64_t t0 = seq2.kept[3];
  const data::SampleRef ref = session.find_sample(sample_id("seq_2", t0));
  EXPECT_EQ(ref.t0, t0);
  const SampleScene scene = session.scene(ref);
  EXPECT_EQ(scene.sample_id, "seq_2@" + std::to_string(t0));
  EXPECT_EQ(scene.prompt, "load the truck");
  ASSERT_EQ(scene.predicted.size(), 60u);
  for (float v : scene.predicted) EXPECT_TRUE(std::isfinite(v));
  // The true path ends on the circle, 2 s (10 steps x 5 ticks x 40 ms) later.
  const auto end = ego_path(scene.truth).back();
  const auto want = circle(kSpeed[2], 2.0);
  EXPECT_NEAR(end[0], want[0], 2e-3);
  EXPECT_NEAR(end[1], want[1], 2e-3);
  // Views as training saw them: the recorded frame, bilinearly resized to 64 x 48.
  data::SampleAssembler assembler(session.dataset().recording(2), config_.data);
  data::Sample raw;
  assembler.assemble(t0, &raw, false);
  for (int v = 0; v < 2; ++v) {
    const io::RgbImage resized = data::resize_bilinear(raw.cameras[size_t(v)], 64, 48);
    EXPECT_EQ(scene.views[size_t(v)].pixels, resized.pixels) << v;
  }
  // The picture: green at the circle's end (lidar_front = base_link - 2 m in x), view pixels exact.
  SampleLayout l;
  const BevStyle style = bev_style_for(config_.lidar);
  const viz::Canvas c = render_sample(scene, style, &l);
  const auto [ex, ey] = bev_pixel(l, style, want[0] - 2.0, want[1]);
  EXPECT_TRUE(green_near(c, ex, ey)) << ex << "," << ey;
  const auto& img = scene.views[0];
  const int f = l.view_scale[0];
  ASSERT_GE(f, 1);
  for (int y = 0; y < img.height * f; y += 3)
    for (int x = 0; x < img.width * f; x += 3) {
      const uint8_t* p = &img.pixels[(size_t(y / f) * img.width + x / f) * 3];
      ASSERT_EQ(c.pixel(l.view_x[0] + x, l.view_y[0] + y), (viz::Color{p[0], p[1], p[2]})) << x << "," << y;
    }
}

TEST_F(VizTest, SamplesAreFoundByIndexIdAndTime) {
  VizSession session(options());
  const auto val = session.dataset().samples(data::Split::Val);
  ASSERT_FALSE(val.empty());
  EXPECT_EQ(session.find_sample("0").t0, val[0].t0);
  EXPECT_EQ(session.find_sample(std::to_string(val.size() - 1)).t0, val.back().t0);
  // A training-split sample by id.
  const auto& seq0 = session.dataset().sequences()[0];
  EXPECT_EQ(session.find_sample(sample_id("seq_0", seq0.kept[1])).sequence, 0);
  // --time: seconds from the first command tick, nearest kept tick.
  const int64_t first = session.dataset().sequences()[2].ticks.front().t0_ns;
  const auto& kept = session.dataset().sequences()[2].kept;
  const data::SampleRef at = session.find_time("seq_2:" + std::to_string((kept[4] - first) * 1e-9 + 0.015));
  EXPECT_EQ(at.t0, kept[4]);
  EXPECT_NEAR(session.seconds_from_start(2, at.t0), (kept[4] - first) * 1e-9, 1e-12);

  EXPECT_NE(error_of([&] { session.find_sample(std::to_string(val.size())); }).find("validation split has"),
            std::string::npos);
  EXPECT_NE(error_of([&] { session.find_sample("seq_9@1"); }).find("no sequence 'seq_9'"), std::string::npos);
  EXPECT_NE(error_of([&] { session.find_sample("seq_2@1"); }).find("no command tick"), std::string::npos);
  EXPECT_NE(error_of([&] { session.find_sample(sample_id("seq_2", first)); }).find("discarded (sequence_edge)"),
            std::string::npos);
  EXPECT_NE(error_of([&] { session.find_sample("bogus"); }).find("SEQUENCE@T0_NS"), std::string::npos);
  EXPECT_NE(error_of([&] { session.find_time("seq_2:100"); }).find("nearest usable sample"), std::string::npos);
  EXPECT_NE(error_of([&] { session.find_time("seq_2"); }).find("SEQUENCE:SECONDS"), std::string::npos);
  EXPECT_NE(error_of([&] { session.find_time("seq_2:1.5x"); }).find("SEQUENCE:SECONDS"), std::string::npos);
}

TEST_F(VizTest, SequenceTraceFollowsTheRecordedCommands) {
  VizSession session(options());
  const SequenceTrace t = session.trace(2, /*step=*/2);
  const auto& seq = session.dataset().sequences()[2];
  ASSERT_EQ(t.t_s.size(), seq.kept.size());
  EXPECT_NEAR(t.step_s, 0.4, 1e-12);  // 2 steps x 5 ticks x 40 ms
  const int64_t first = seq.ticks.front().t0_ns;
  for (size_t i = 0; i < t.t_s.size(); ++i) {
    EXPECT_NEAR(t.t_s[i], (seq.kept[i] - first) * 1e-9 + 0.4, 1e-9);
    EXPECT_NEAR(t.truth[i][0], kSpeed[2], 1e-6);  // commanded vx
    // Commanded articulation 0.1 + 1e-3 * tick number, at tick t0 + 10.
    EXPECT_NEAR(t.truth[i][1], 0.1 + 1e-3 * double((seq.kept[i] - sensvla::testing::kBaseNs) / (40 * 1000000) + 10),
                1e-6);
    for (double p : t.predicted[i]) EXPECT_TRUE(std::isfinite(p));
  }
  const SequenceTrace every3 = session.trace(2, 0, 3);
  EXPECT_EQ(every3.t_s.size(), (seq.kept.size() + 2) / 3);
  EXPECT_NE(error_of([&] { session.trace(2, 10); }).find("--step 10"), std::string::npos);
}

TEST_F(VizTest, SensvlaSceneCarriesTheCloudAndItsHeights) {
  const std::string bev = policy::testing::write_tiny_bev(root_->path(), config_);
  auto model = policy::build_policy_model(config_, policy::ModelKind::SensVLA, torch::kCPU, "", bev);
  policy::save_policy_checkpoint(model, stats_, checkpoint("sensvla"), trained_at_64x48());
  VizSession session(options("sensvla"));
  EXPECT_EQ(session.model(), "sensvla");
  const SampleScene scene = session.scene(session.find_sample("2"));
  ASSERT_GT(scene.points.size(), 0u);
  for (float v : scene.predicted) EXPECT_TRUE(std::isfinite(v));
  // The fixture's wall points stand 0.5..0.9 m above the ground (lidar 1.5 m up).
  for (size_t i = 0; i < scene.points.size(); i += 5) {
    const double h = scene.lidar_in_base.apply({scene.points[i], scene.points[i + 1], scene.points[i + 2]})[2];
    EXPECT_NEAR(h, 0.7, 0.21) << i / 5;
  }
  SampleLayout l;
  render_sample(scene, bev_style_for(config_.lidar), &l);
  EXPECT_GT(l.points_drawn, 0);
}

TEST_F(VizTest, CliWritesTheSamplePngAndItsSummary) {
  const std::string out = root_->file("sample.png");
  auto r = run(viz("--sample 1 --out " + out + " --json"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["split"], "val");
  EXPECT_EQ(j["model"], "baseline");
  const std::string bytes = sensvla::testing::read_bytes(out);
  const io::RgbImage png = io::decode_png(reinterpret_cast<const uint8_t*>(bytes.data()), bytes.size(), out);
  EXPECT_EQ(png.width, j["width"].get<int>());
  EXPECT_EQ(png.height, j["height"].get<int>());
  // The green path ends on the circle at the PNG pixel the layout says.
  std::string seq;
  int64_t t0 = 0;
  ASSERT_TRUE(parse_sample_id(j["sample"], &seq, &t0));
  EXPECT_EQ(seq, "seq_2");
  const auto want = circle(kSpeed[2], 2.0);
  const auto& lay = j["layout"];
  const double ppm = lay["pixels_per_metre"], x_max = lay["area_m"][1], y_max = lay["area_m"][3];
  const int bx = lay["bev"][0], by = lay["bev"][1];
  viz::Canvas c(png.width, png.height);
  c.image() = png;
  EXPECT_TRUE(green_near(c, bx + int(std::floor((y_max - want[1]) * ppm)),
                         by + int(std::floor((x_max - want[0] + 2.0) * ppm))));
  // The human summary is one line.
  auto human = run(viz("--time seq_2:2.0 --out " + root_->file("time.png") + " --quiet"));
  ASSERT_EQ(human.exit_code, 0) << human.err;
  EXPECT_NE(human.out.find("seq_2@"), std::string::npos);
  EXPECT_NE(human.out.find("FDE"), std::string::npos);
  EXPECT_EQ(std::count(human.out.begin(), human.out.end(), '\n'), 1);
}

TEST_F(VizTest, CliWritesTheSequencePng) {
  const std::string out = root_->file("seq.png");
  auto r = run(viz("--sequence seq_2 --every 2 --out " + out + " --json"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["sequence"], "seq_2");
  EXPECT_EQ(j["samples"], 8);  // 15 kept ticks, every second one
  for (const char* k : {"vx", "steer", "dx", "dy", "arm_rate", "bucket_rate"}) EXPECT_TRUE(j["rmse"].contains(k)) << k;
  const std::string bytes = sensvla::testing::read_bytes(out);
  EXPECT_EQ(io::decode_png(reinterpret_cast<const uint8_t*>(bytes.data()), bytes.size(), out).width,
            j["width"].get<int>());
}

// Runs `sensvla viz ARGS --out DIR/x.png` for each case and expects exit 2,
// the message on one stderr line, and nothing written to DIR.
void expect_bad_input(const std::vector<std::pair<std::string, std::string>>& cases, const std::string& tail,
                      const std::string& out_dir) {
  for (const auto& [args, message] : cases) {
    auto r = run(sensvla::testing::sensvla_binary() + " viz" + args + tail + " --quiet --out " + out_dir + "/x.png");
    EXPECT_EQ(r.exit_code, 2) << args << "\n" << r.err;
    EXPECT_NE(r.err.find(message), std::string::npos) << args << "\n" << r.err;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
    EXPECT_TRUE(fs::is_empty(out_dir)) << args;
  }
}

TEST_F(VizTest, CliUnknownSamplesAndSequencesExitTwoWithoutPng) {
  const std::string out_dir = root_->path() + "/bad";
  fs::create_directories(out_dir);
  const std::string good = " --checkpoint " + checkpoint("baseline");
  expect_bad_input({{good + " --sample 99", "validation split has"},
                    {good + " --sample seq_2@5", "no command tick"},
                    {good + " --sequence nope", "no sequence 'nope'"}},
                   " --data " + data_ + " --split " + split_, out_dir);
}

TEST_F(VizTest, CliBadTimeModeOrStepExitsTwoWithoutPng) {
  const std::string out_dir = root_->path() + "/bad";
  fs::create_directories(out_dir);
  const std::string good = " --checkpoint " + checkpoint("baseline");
  expect_bad_input({{good + " --time seq_2:50", "nearest usable sample"},
                    {good + " --sample 0 --sequence seq_2", "exactly one of"},
                    {good + " --sequence seq_2 --step 12", "--step 12"}},
                   " --data " + data_ + " --split " + split_, out_dir);
}

TEST_F(VizTest, CliBadOrMismatchedCheckpointExitsTwoWithoutPng) {
  // A checkpoint whose statistics are not this data's, and a directory that is no checkpoint.
  auto baseline = policy::build_policy_model(config_, policy::ModelKind::Baseline, torch::kCPU);
  policy::save_policy_checkpoint(baseline, policy::testing::tiny_stats(), checkpoint("other"), trained_at_64x48());
  fs::create_directories(checkpoint("empty"));
  const std::string out_dir = root_->path() + "/bad";
  fs::create_directories(out_dir);
  const std::string tail = " --data " + data_ + " --split " + split_;
  expect_bad_input({{" --checkpoint " + checkpoint("empty") + " --sample 0", "state.json"},
                    {" --checkpoint " + checkpoint("other") + " --sample 0", "norm_stats."}},
                   tail, out_dir);
  // --allow-other-data draws with the checkpoint's own statistics.
  auto r = run(sensvla::testing::sensvla_binary() + " viz --checkpoint " + checkpoint("other") +
               " --allow-other-data --sample 0 --quiet" + tail + " --out " + out_dir + "/x.png");
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_TRUE(fs::exists(out_dir + "/x.png"));
}

TEST(VizChecks, ControlRateMismatchIsBadInput) {
  data::Recording r;
  r.path = "x.mcap";
  for (int i = 0; i < 50; ++i) r.command.stamps.push_back(int64_t{i} * 40'000'000);  // 25 Hz
  DataConfig c;
  EXPECT_NEAR(policy::command_rate_hz(r), 25.0, 1e-9);
  EXPECT_EQ(error_of([&] { policy::check_control_rate(r, c, "ckpt"); }), "");
  c.control_hz = 50;
  const std::string e = error_of([&] { policy::check_control_rate(r, c, "ckpt"); });
  EXPECT_NE(e.find("x.mcap"), std::string::npos);
  EXPECT_NE(e.find("25.00 Hz"), std::string::npos);
  EXPECT_NE(e.find("50.00"), std::string::npos);
}

}  // namespace
}  // namespace sensvla::eval
