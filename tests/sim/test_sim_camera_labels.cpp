// Camera labels (per-pixel class and depth, camera.h CameraLabels) against
// geometry: an analytic scene (flat ground, a box, sky) solved by hand for
// every pixel; on generated sites each labelled pixel's 3-D point, rebuilt
// from its depth, lies on the surface of its class (pile pixels over the
// pile, ground on the ground); asking for labels leaves the image and the
// noise untouched; a session records them at the camera rate as 16UC2,
// and only when asked.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <map>
#include <vector>

#include "io/mcap_reader.h"
#include "io/ros_messages.h"
#include "sim/camera.h"
#include "sim/recorder.h"
#include "sim/scene.h"
#include "sim/sensors.h"
#include "sim/simulator.h"
#include "sim_test_util.h"
#include "test_util.h"

namespace sensvla::sim {
namespace {

using Renderer = void (*)(const CameraSpec&, const Pose&, const World&, Rng&, std::vector<uint8_t>*, CameraLabels*);
void lattice(const CameraSpec& s, const Pose& p, const World& w, Rng& r, std::vector<uint8_t>* rgb, CameraLabels* l) {
  render_camera(s, p, w, {}, 0, r, rgb, nullptr, true, l);
}
void exact(const CameraSpec& s, const Pose& p, const World& w, Rng& r, std::vector<uint8_t>* rgb, CameraLabels* l) {
  render_camera_exact(s, p, w, {}, 0, r, rgb, l);
}

// A level camera 2 m above flat ground looking along +x at a box whose
// front face is the plane x = 19.5 (|y| <= 2, 0 <= z <= 3). Per pixel ray
// (a, b, 1) in the optical frame (x right, y down): the face at depth 19.5
// where -2 <= -19.5 a <= 2 and 0 <= 2 - 19.5 b <= 3, else the ground at
// depth 2 / b for b > 0, else sky. Pixels whose corners disagree are skipped.
TEST(SimCameraLabels, AnalyticSceneEveryPixel) {
  World w = testing::flat_world();
  w.boxes.push_back({{20, 0, 1.5}, 0, {0.5, 2, 1.5}, Material::DumpTarget});
  w.finalize();
  CameraSpec spec;
  spec.width = 96, spec.height = 72, spec.noise = 0;
  spec.mount = {{0, 0, 2}, 0, 0};
  const Pose cam = Pose{} * camera_mount_pose(spec.mount);
  ASSERT_NEAR(cam.t.z, 2.0, 1e-12);
  const Intrinsics k = camera_intrinsics(spec);
  auto expected = [&](double a, double b, double* depth) {
    if (std::abs(19.5 * a) <= 2 && 2 - 19.5 * b >= 0 && 2 - 19.5 * b <= 3) return *depth = 19.5, Material::DumpTarget;
    if (b > 0) return *depth = 2 / b, Material::Ground;
    return *depth = 0, Material::None;
  };
  for (Renderer render : {&exact, &lattice}) {
    std::vector<uint8_t> rgb;
    CameraLabels l;
    Rng rng(1);
    render(spec, cam, w, rng, &rgb, &l);
    ASSERT_EQ(l.width, k.width);
    ASSERT_EQ(l.cls.size(), size_t(k.width) * k.height);
    int checked = 0, counts[6] = {};
    for (int v = 0; v < k.height; ++v)
      for (int u = 0; u < k.width; ++u) {
        double d = 0, dc = 0;
        const Material m = expected((u - k.cx) / k.fx, (v - k.cy) / k.fy, &d);
        bool edge = false;
        for (double du : {-0.5, 0.5})
          for (double dv : {-0.5, 0.5}) edge |= expected((u + du - k.cx) / k.fx, (v + dv - k.cy) / k.fy, &dc) != m;
        if (edge) continue;
        const size_t i = size_t(v) * k.width + u;
        ASSERT_EQ(int(l.cls[i]), int(m)) << "pixel " << u << "," << v << (render == &exact ? " exact" : " lattice");
        EXPECT_NEAR(l.depth[i], d, 1e-4 * d + 1e-5) << "pixel " << u << "," << v;
        ++checked, ++counts[int(m)];
      }
    EXPECT_GT(checked, k.width * k.height * 9 / 10);
    EXPECT_GT(counts[0], 500);
    EXPECT_GT(counts[1], 500);
    EXPECT_GT(counts[4], 30);
  }
}

// Generated loading and tunnel scenes at the eight check views: the image
// is the same with labels as without (bit for bit, noise on); a pixel is
// class 0 exactly where its ray met nothing, so above the horizon on the
// surface only sky and tall objects; rebuilt from depth, a ground or pile
// pixel lies on the static surface and the class the BEV query gives there
// is the label (pile pixels where the pile is).
TEST(SimCameraLabels, LabelsLieOnTheirSurfaces) {
  for (Scenario sc : {Scenario::Loading, Scenario::Driving}) {
    Rng scene_rng(7);
    const Scene scene = make_scene(sc, scene_rng, 60);
    const World& w = scene.world;
    int pile = 0, ground = 0, agree = 0, surface = 0;
    for (const CameraView& v : camera_check_views(w, scene.start_x, scene.start_y, scene.start_yaw)) {
      CameraSpec spec = v.spec;
      spec.noise = 2;
      std::vector<uint8_t> plain, with;
      CameraLabels l;
      Rng r1(5), r2(5);
      render_camera(spec, v.world_from_optical, w, v.lights, 0, r1, &plain);
      render_camera(spec, v.world_from_optical, w, v.lights, 0, r2, &with, nullptr, true, &l);
      ASSERT_EQ(plain, with) << scenario_name(sc);
      const Intrinsics k = camera_intrinsics(spec);
      for (int y = 0; y < k.height; ++y)
        for (int x = 0; x < k.width; ++x) {
          const size_t i = size_t(y) * k.width + x;
          const Material m = static_cast<Material>(l.cls[i]);
          if (m == Material::None) {
            EXPECT_EQ(l.depth[i], 0.0f);
            continue;
          }
          ASSERT_GT(l.depth[i], 0.0f);
          if (m != Material::Ground && m != Material::Pile) continue;
          const Vec3 p = v.world_from_optical.apply({(x - k.cx) / k.fx * l.depth[i], (y - k.cy) / k.fy * l.depth[i], l.depth[i]});
          double g = 0, top = 0;
          Material c = Material::None;
          w.classify(p.x, p.y, -1, &g, &top, &c);
          if (w.underground) continue;  // the floor is the tunnel's; classify() is the surface's BEV query here
          ++surface;
          pile += m == Material::Pile, ground += m == Material::Ground;
          agree += c == m && std::abs(p.z - w.surface_height(p.x, p.y)) < 0.02 + 0.002 * l.depth[i];
        }
    }
    if (sc == Scenario::Loading) {
      EXPECT_GT(pile, 200);
      EXPECT_GT(ground, 2000);
      EXPECT_GT(agree, 0.995 * surface) << agree << " of " << surface;
    }
  }
}

// A 2 s loading sequence with and without labels: the same camera bytes;
// with them, one 16UC2 label image per rendered frame of each camera at the
// frame's stamp (every transmitted frame has one), class ids of Material,
// depth in cm; without, no label channel at all.
TEST(SimCameraLabels, SessionRecordsThemOnlyWhenAsked) {
  sensvla::testing::TempDir dir;
  SimOptions o;
  o.scenario = "loading", o.duration_s = 2, o.seed = 3, o.faults = false;
  auto read = [](const std::string& path) {
    std::map<std::string, std::vector<std::vector<uint8_t>>> out;
    io::McapReader::open(path)->read_messages({}, [&](const io::MessageView& m) {
      out[m.channel->topic].emplace_back(m.data, m.data + m.size);
    });
    return out;
  };
  simulate_sequence(o, 0, dir.file("plain.mcap"));
  o.camera_labels = true;
  simulate_sequence(o, 0, dir.file("labels.mcap"));
  auto plain = read(dir.file("plain.mcap")), with = read(dir.file("labels.mcap"));
  EXPECT_EQ(plain.count(topic_name(kLabelsFront)), 0u);
  for (int cam = 0; cam < 2; ++cam) {
    const std::string image_topic = topic_name(cam ? kCameraRear : kCameraFront);
    EXPECT_EQ(plain[image_topic], with[image_topic]);
    const auto& labels = with[topic_name(cam ? kLabelsRear : kLabelsFront)];
    ASSERT_GE(labels.size(), with[image_topic].size());
    ASSERT_GE(labels.size(), 25u);  // 15 Hz for 2 s
    std::map<uint64_t, int> label_stamps;
    int sky = 0, ground = 0;
    for (const auto& bytes : labels) {
      auto img = io::decode<io::msg::Image>(bytes.data(), bytes.size());
      ASSERT_EQ(img.encoding, "16UC2");
      ASSERT_EQ(img.step, img.width * 4);
      ASSERT_EQ(img.data.size(), size_t(img.step) * img.height);
      label_stamps[io::time_to_ns(img.header.stamp)] = 1;
      for (size_t p = 0; p < size_t(img.width) * img.height; ++p) {
        uint16_t c, d;
        std::memcpy(&c, &img.data[4 * p], 2), std::memcpy(&d, &img.data[4 * p + 2], 2);
        ASSERT_LE(c, 5);
        ASSERT_EQ(c == 0, d == 0);
        sky += c == 0, ground += c == 1;
      }
    }
    EXPECT_GT(sky, 0);
    EXPECT_GT(ground, 0);
    for (const auto& bytes : with[image_topic]) {
      auto img = io::decode<io::msg::CompressedImage>(bytes.data(), bytes.size());
      EXPECT_TRUE(label_stamps.count(io::time_to_ns(img.header.stamp)));
    }
  }
}

}  // namespace
}  // namespace sensvla::sim
