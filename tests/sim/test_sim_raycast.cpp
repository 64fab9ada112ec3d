// Ray casting against hand-solved geometry: the heightfield on a tilted
// plane (which its bilinear cells reproduce exactly) and on random relief
// against brute-force marching; boxes, spheres, cylinders and tunnel walls
// in closed form; the culled per-frame path against testing every object;
// lidar sweeps whose range error is the configured noise and nothing else.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <string>

#include "sim/rng.h"
#include "sim/scene.h"
#include "sim/sensors.h"
#include "sim_test_util.h"

namespace sensvla::sim {
namespace {

Vec3 random_dir(Rng& rng, double zmin, double zmax) {
  const double z = rng.uniform(zmin, zmax), a = rng.uniform(-M_PI, M_PI), r = std::sqrt(1 - z * z);
  return {r * std::cos(a), r * std::sin(a), z};
}

TEST(SimRaycast, HeightfieldTiltedPlaneIsExact) {
  // z = 0.05 x - 0.03 y + 1 on every vertex.
  Heightfield h(-50, -40, 0.5, 201, 161);
  for (int j = 0; j < h.ny(); ++j)
    for (int i = 0; i < h.nx(); ++i) {
      const double x = h.x0() + i * h.cell(), y = h.y0() + j * h.cell();
      h.set(i, j, static_cast<float>(0.05 * x - 0.03 * y + 1));
    }
  h.update_tiles();
  const Vec3 n = normalized({-0.05, 0.03, 1});
  Rng rng(3);
  int hits = 0;
  for (int k = 0; k < 2000; ++k) {
    const Vec3 o{rng.uniform(-20, 20), rng.uniform(-15, 15), rng.uniform(4, 8)};
    const Vec3 d = random_dir(rng, -0.9, -0.02);
    // Analytic: n . (o + t d - p0) = 0 with p0 = (0, 0, 1).
    const double t_ref = -dot(n, o - Vec3{0, 0, 1}) / dot(n, d);
    const Vec3 p = o + t_ref * d;
    const bool inside = p.x > h.x0() && p.x < h.x1() && p.y > h.y0() && p.y < h.y1();
    double t;
    Vec3 normal;
    const bool hit = h.raycast(o, d, 0, 500, &t, &normal);
    ASSERT_EQ(hit, inside) << k;
    if (!hit) continue;
    ++hits;
    // float storage of the vertex heights: ~1e-6 relative.
    EXPECT_NEAR(t, t_ref, 1e-4 * std::max(1.0, t_ref)) << k;
    EXPECT_NEAR(dot(normal, n), 1.0, 1e-6);
  }
  EXPECT_GT(hits, 1500);
}

TEST(SimRaycast, HeightfieldMatchesBruteForceMarching) {
  Rng rng(11);
  Scene scene = make_loading_scene(rng);
  const World& w = scene.world;
  for (int k = 0; k < 400; ++k) {
    const Vec3 o{rng.uniform(-10, 30), rng.uniform(-15, 15), w.surface_height(0, 0) + rng.uniform(2, 5)};
    const Vec3 d = random_dir(rng, -0.5, 0.05);
    double t;
    Vec3 n;
    bool hit = w.terrain.raycast(o, d, 0, 120, &t, &n);
    double tp;
    if (!w.pile.empty() && w.pile.raycast(o, d, 0, hit ? t : 120, &tp, &n)) t = tp, hit = true;
    // Reference: march in 1 cm steps until below the surface.
    double ref = -1;
    for (double s = 0; s < 120; s += 0.01) {
      const Vec3 p = o + s * d;
      if (p.z <= w.surface_height(p.x, p.y)) {
        ref = s;
        break;
      }
    }
    ASSERT_EQ(hit, ref >= 0) << k;
    if (hit) {
      EXPECT_NEAR(t, ref, 0.011) << k;
    }
  }
}

// The tiled walk against the plain every-cell DDA: same hit, same t, same
// normal, on the terrain and on a pile before and after digging (which
// updates part of the tile maxima), for rays from every height and direction.
TEST(SimRaycast, HeightfieldTilesEqualEveryCellWalk) {
  Rng rng(17);
  Scene scene = make_loading_scene(rng);
  World& w = scene.world;
  auto compare = [&](const Heightfield& h, const char* what) {
    int hits = 0;
    for (int k = 0; k < 20000; ++k) {
      const Vec3 o{rng.uniform(h.x0() - 20, h.x1() + 20), rng.uniform(h.y0() - 20, h.y1() + 20),
                   rng.uniform(-1.0, h.max_height() + 4)};
      Vec3 d = random_dir(rng, -0.95, 0.3);
      if (k % 50 == 0) d = k % 100 ? Vec3{0, 0, -1} : normalized({1, 0, -0.1});  // axis-aligned cases
      double ta = 0, tb = 0;
      Vec3 na, nb;
      const double t_min = k % 3 ? 0.0 : rng.uniform(0, 60);  // a walk may start anywhere along the ray (fans)
      const bool ha = h.raycast(o, d, t_min, 400, &ta, &na), hb = h.raycast_reference(o, d, t_min, 400, &tb, &nb);
      ASSERT_EQ(ha, hb) << what << " ray " << k;
      if (!ha) continue;
      ++hits;
      ASSERT_NEAR(ta, tb, 1e-9) << what << " ray " << k;
      ASSERT_NEAR(dot(na, nb), 1.0, 1e-12) << what << " ray " << k;
    }
    EXPECT_GT(hits, 2000) << what;
  };
  compare(w.terrain, "terrain");
  compare(w.pile, "pile");
  const double cut = w.dig(scene.site.pile_x - 5, scene.site.pile_y, 0, 1.5, 1.4, w.ground_height(scene.site.pile_x, 0) + 0.5, 4.0);
  EXPECT_GT(cut, 0.5);
  compare(w.pile, "dug pile");
}

TEST(SimRaycast, PrimitivesInClosedForm) {
  Hit h;
  // Sphere of radius 2 at (10, 0, 0), ray along +x from the origin: t = 8.
  ASSERT_TRUE(ray_sphere({{10, 0, 0}, 2, Material::Rock}, {0, 0, 0}, {1, 0, 0}, 0, 100, &h));
  EXPECT_NEAR(h.t, 8, 1e-12);
  EXPECT_NEAR(h.normal.x, -1, 1e-12);
  // Box rotated 90 deg: half extents (1, 3, 1) become 3 along x.
  ASSERT_TRUE(ray_box({{10, 0, 1}, M_PI / 2, {1, 3, 1}}, {0, 0, 1}, {1, 0, 0}, 0, 100, &h));
  EXPECT_NEAR(h.t, 7, 1e-9);
  EXPECT_NEAR(h.normal.x, -1, 1e-9);
  // Vertical cylinder r = 0.5 at (5, 1): a ray along x at y = 1.3 hits at x = 5 - sqrt(0.25 - 0.09).
  ASSERT_TRUE(ray_cylinder({5, 1, 0.5, 0, 3}, {0, 1.3, 1}, {1, 0, 0}, 0, 100, &h));
  EXPECT_NEAR(h.t, 5 - std::sqrt(0.16), 1e-12);
  EXPECT_FALSE(ray_cylinder({5, 1, 0.5, 0, 3}, {0, 1.3, 3.5}, {1, 0, 0}, 0, 100, &h));  // above it
  ASSERT_TRUE(ray_cylinder({5, 1, 0.5, 0, 3}, {5, 1, 10}, {0, 0, -1}, 0, 100, &h));      // onto the cap
  EXPECT_NEAR(h.t, 7, 1e-12);
}

TEST(SimRaycast, StraightTunnelWallsFloorAndArch) {
  Tunnel t;
  t.build({0, 50, 100}, {0, 0, 0}, {3, 3}, {5, 5}, 0.2);
  Hit h;
  // Sideways at z = 1: the left wall u = 3.
  ASSERT_TRUE(t.raycast({20, 0, 1}, normalized({0, 1, 0}), 0, 100, &h));
  EXPECT_NEAR(h.t, 3, 1e-12);
  EXPECT_EQ(h.material, Material::Wall);
  // Up from the centreline: the crown z = 5.
  ASSERT_TRUE(t.raycast({20, 0, 1}, {0, 0, 1}, 0, 100, &h));
  EXPECT_NEAR(h.t, 4, 1e-12);
  // 45 deg up and left from (20, 0, 1): z = 1 + s, u = s meets z = 5 - 0.2 u^2
  // at 0.2 s^2 + s - 4 = 0 -> s = (-1 + sqrt(4.2)) / 0.4, before the wall (s = 3).
  const double s = (-1 + std::sqrt(4.2)) / 0.4;
  ASSERT_TRUE(t.raycast({20, 0, 1}, normalized({0, 1, 1}), 0, 100, &h));
  EXPECT_NEAR(h.t, s * std::sqrt(2.0), 1e-9);
  // Along the tunnel crossing the joint at x = 50, down to the floor.
  const Vec3 d = normalized({40, 0, -1});
  ASSERT_TRUE(t.raycast({20, 0, 1}, d, 0, 100, &h));
  EXPECT_NEAR(h.t, std::sqrt(40.0 * 40 + 1), 1e-9);
  EXPECT_EQ(h.material, Material::Ground);
  // Out through the far portal: no return.
  EXPECT_FALSE(t.raycast({20, 0, 1}, {1, 0, 0}, 0, 500, &h));
}

// The walk keeps per-thread terms of the last ray origin: they belong to
// one tunnel's geometry, so the same origin in another tunnel, or in the
// same object built again, gets that geometry's walls (closed form).
TEST(SimRaycast, TunnelWalkTermsFollowTheGeometry) {
  Tunnel narrow, wide;
  narrow.build({0, 10, 20, 30}, {0, 0, 0, 0}, {2.5, 2.5, 2.5}, {5, 5, 5}, 0.2);
  wide.build({0, 10, 20, 30}, {0, 0, 0, 0}, {3.5, 3.5, 3.5}, {5, 5, 5}, 0.2);
  const Vec3 o{15, 0, 1}, left{0, 1, 0};
  Hit h;
  for (int k = 0; k < 2; ++k) {
    ASSERT_TRUE(narrow.raycast(o, left, 1, 100, &h));
    EXPECT_NEAR(h.t, 2.5, 1e-12);
    ASSERT_TRUE(wide.raycast(o, left, 1, 100, &h));
    EXPECT_NEAR(h.t, 3.5, 1e-12);
  }
  narrow.build({0, 10, 20, 30}, {1, 1, 1, 1}, {2.5, 2.5, 2.5}, {5, 5, 5}, 0.2);  // moved 1 m left
  ASSERT_TRUE(narrow.raycast(o, left, 1, 100, &h));
  EXPECT_NEAR(h.t, 3.5, 1e-12);
  // Down the corridor from the same origin, straight through two joints to the far portal.
  EXPECT_FALSE(wide.raycast(o, {1, 0, 0}, 1, 100, &h));
  ASSERT_TRUE(wide.raycast(o, normalized({10, 0, -1}), 1, 100, &h));
  EXPECT_NEAR(h.t, std::sqrt(101.0), 1e-9);
}

// The tunnel walk that skips segments a ray passes straight through
// against solving every segment, on generated tunnels (curves, width
// steps at the joints, side galleries): the same hits, the same surfaces.
// Calls ray(tunnel, rng, o, segment, where) for `count` random origins in
// each of three tunnels: o is inside the tunnel (off the centreline, 0.3-4 m
// up) in `segment`; rng is the tunnel's ray stream (seed + stream) for the
// ray to draw its directions from; `where` names the ray for a failure.
template <class F>
void for_tunnel_origins(uint64_t stream, int count, F&& ray) {
  for (uint64_t seed : {3, 4, 5}) {
    Rng rng(seed);
    const Scene scene = make_tunnel_scene(rng, 60);
    const Tunnel& tunnel = scene.world.tunnel;
    Rng ray_rng(seed + stream);
    for (int k = 0; k < count && !::testing::Test::HasFatalFailure(); ++k) {
      double x, y, tx, ty;
      tunnel.at_arclength(ray_rng.uniform(2, tunnel.length() - 2), &x, &y, &tx, &ty);
      const int near = tunnel.locate(x, y, 0);
      if (near < 0) continue;
      const double u = ray_rng.uniform(-2.3, 2.3);
      const Vec3 o{x - ty * u, y + tx * u, ray_rng.uniform(0.3, 4.0)};
      const int at = tunnel.locate(o.x, o.y, near);
      if (at < 0) continue;
      ray(tunnel, ray_rng, o, at, "seed " + std::to_string(seed) + " ray " + std::to_string(k));
    }
  }
}

TEST(SimRaycast, TunnelWalkEqualsSolvingEverySegment) {
  int hits = 0, rays = 0;
  for_tunnel_origins(10, 20000, [&](const Tunnel& tunnel, Rng& rng, const Vec3& o, int at, const std::string& where) {
    const double az = rng.uniform(-M_PI, M_PI), el = rng.uniform(-0.6, 0.6);
    const Vec3 d{std::cos(el) * std::cos(az), std::cos(el) * std::sin(az), std::sin(el)};
    Hit a, b;
    const bool ha = tunnel.raycast(o, d, at, 150, &a), hb = tunnel.raycast_reference(o, d, at, 150, &b);
    ++rays;
    ASSERT_EQ(ha, hb) << where;
    if (!ha) return;
    ++hits;
    ASSERT_NEAR(a.t, b.t, 1e-9 * std::max(1.0, b.t)) << where;
    ASSERT_NEAR(dot(a.normal, b.normal), 1.0, 1e-9) << where;
    ASSERT_EQ(a.material, b.material) << where;
  });
  EXPECT_GT(rays, 50000);
  EXPECT_GT(hits, rays * 9 / 10);
}

// Rays from one origin whose directions are positive combinations of a few
// bounding rays' go straight through every segment those all went straight
// through, so a walk resumed where the bounding rays stopped going straight
// (Tunnel::shared_run()) hits what the walk that solves every segment hits.
TEST(SimRaycast, TunnelWalkResumesWhereBoundingRaysWentStraight) {
  int rays = 0, resumed = 0;
  long skipped = 0;
  for_tunnel_origins(20, 3000, [&](const Tunnel& tunnel, Rng& rng, const Vec3& o, int at, const std::string& where) {
    // Four bounding rays around a random axis, up to ~17 deg from it.
    const double az = rng.uniform(-M_PI, M_PI), el = rng.uniform(-0.4, 0.4), spread = rng.uniform(0.002, 0.3);
    Vec3 bound[4];
    int run = at;
    for (int c = 0; c < 4; ++c) {
      const double a = az + rng.uniform(-spread, spread), e = el + rng.uniform(-spread, spread);
      bound[c] = {std::cos(e) * std::cos(a), std::cos(e) * std::sin(a), std::sin(e)};
      Hit h;
      int straight;
      tunnel.raycast(o, bound[c], at, at, 150, &h, &straight);
      run = c == 0 ? straight : Tunnel::shared_run(at, run, straight);
    }
    resumed += run != at;
    skipped += std::abs(run - at);
    for (int j = 0; j < 4; ++j) {
      double w[4], sum = 0;
      for (double& v : w) sum += v = rng.uniform(0, 1);
      Vec3 d{0, 0, 0};
      for (int c = 0; c < 4; ++c) d = d + (w[c] / sum) * bound[c];
      d = normalized(d);
      Hit a, b;
      int straight;
      const bool ha = tunnel.raycast(o, d, at, run, 150, &a, &straight), hb = tunnel.raycast_reference(o, d, at, 150, &b);
      ++rays;
      ASSERT_EQ(ha, hb) << where << ", resumed at " << run << " from " << at;
      if (!ha) continue;
      ASSERT_NEAR(a.t, b.t, 1e-9 * std::max(1.0, b.t)) << where;
      ASSERT_NEAR(dot(a.normal, b.normal), 1.0, 1e-9) << where;
      ASSERT_EQ(a.material, b.material) << where;
    }
  });
  EXPECT_GT(rays, 30000);
  EXPECT_GT(resumed, rays / 4 / 2);  // most fans share a run, which the resumed walks skip
  EXPECT_GT(skipped, 2 * resumed);
}

// In a tunnel a column's middle beams resume their walks where its lowest
// and highest went straight (with fans): the same points as casting every
// beam from scratch.
TEST(SimRaycast, TunnelLidarFansEqualCastingEveryBeam) {
  Rng rng(7);
  const Scene scene = make_tunnel_scene(rng, 60);
  const World& w = scene.world;
  size_t points = 0;
  for (int trial = 0; trial < 12; ++trial) {
    double x, y, tx, ty;
    w.tunnel.at_arclength(rng.uniform(5, w.tunnel.length() - 5), &x, &y, &tx, &ty);
    const double u = rng.uniform(-1.5, 1.5);
    const Vec3 o{x - ty * u, y + tx * u, rng.uniform(1.5, 3.8)};
    const double yaw = std::atan2(ty, tx) + rng.uniform(-0.4, 0.4), pitch = rng.uniform(-0.1, 0.1);
    const Vec3 v{2 * tx, 2 * ty, 0};
    auto pose_at = [&](double dt) { return Pose{rot_ypr(yaw + 0.3 * dt, pitch, 0.0), o + dt * v}; };
    std::vector<LidarPoint> fans, every;
    Rng r1(trial), r2(trial);
    const int hint = w.tunnel.locate(o.x, o.y, 0);
    lidar_sweep(LidarSpec{}, w, pose_at, hint, r1, &fans, true);
    lidar_sweep(LidarSpec{}, w, pose_at, hint, r2, &every, false);
    ASSERT_EQ(fans.size(), every.size()) << trial;
    for (size_t i = 0; i < fans.size(); ++i) {
      ASSERT_EQ(fans[i].ring, every[i].ring) << trial << " " << i;
      ASSERT_EQ(fans[i].x, every[i].x) << trial << " " << i;
      ASSERT_EQ(fans[i].y, every[i].y) << trial << " " << i;
      ASSERT_EQ(fans[i].z, every[i].z) << trial << " " << i;
    }
    points += fans.size();
  }
  EXPECT_GT(points, 50000u);
}

// The static cast (pile first, then the terrain up to the pile's hit) is
// the nearer of the two surfaces' own full casts, the pile on a tie.
// Over its footprint the pile is the whole static surface (the terrain is
// not cast under it), which is the nearer of the two surfaces because the
// pile's grid holds the terrain exactly where no material lies, and material
// never sinks below the ground, also after digging and slumping.
TEST(SimRaycast, StaticCastIsTheNearerOfTerrainAndPile) {
  Rng rng(8);
  Scene scene = make_loading_scene(rng);
  World& w = scene.world;
  Rng dig_rng(3);
  for (int k = 0; k < 12; ++k)
    w.dig(scene.site.pile_x - 6 + dig_rng.uniform(-1, 1), scene.site.pile_y + dig_rng.uniform(-3, 3),
          dig_rng.uniform(-0.5, 0.5), 1.4, 1.3, w.ground_height(scene.site.pile_x, scene.site.pile_y) - 0.5, 2.5);
  double below = 0;
  for (int j = 0; j < w.pile.ny(); ++j)
    for (int i = 0; i < w.pile.nx(); ++i)
      below = std::max(below, w.ground_height(w.pile.x0() + i * w.pile.cell(), w.pile.y0() + j * w.pile.cell()) - w.pile.at(i, j));
  EXPECT_LT(below, 1e-5);  // float rounding only
  Rng point_rng(4);
  for (int k = 0; k < 20000; ++k) {  // between vertices too: bilinear over a quarter of a terrain cell
    const double x = point_rng.uniform(w.pile.x0(), w.pile.x1()), y = point_rng.uniform(w.pile.y0(), w.pile.y1());
    ASSERT_GT(w.pile.height(x, y), w.ground_height(x, y) - 1e-5) << x << " " << y;
  }
  const RayContext ctx = w.prepare({scene.site.pile_x, scene.site.pile_y, 0}, 80, 0);
  Rng ray_rng(9);
  int pile_hits = 0, terrain_hits = 0;
  for (int k = 0; k < 20000; ++k) {
    const double r = ray_rng.uniform(4, 30), a = ray_rng.uniform(-M_PI, M_PI);
    const double x = scene.site.pile_x + r * std::cos(a), y = scene.site.pile_y + r * std::sin(a);
    const Vec3 o{x, y, w.surface_height(x, y) + ray_rng.uniform(1.5, 4.0)};
    const double az = ray_rng.uniform(-M_PI, M_PI), el = ray_rng.uniform(-0.5, 0.2);
    const Vec3 d{std::cos(el) * std::cos(az), std::cos(el) * std::sin(az), std::sin(el)};
    double tt = 0, tp = 0;
    Vec3 nt, np;
    const bool ht = w.terrain.raycast(o, d, 0, 80, &tt, &nt), hp = w.pile.raycast(o, d, 0, 80, &tp, &np);
    Hit h;
    const bool found = w.cast_static(ctx, o, d, 80, &h);
    ASSERT_EQ(found, ht || hp) << k;
    if (!found) continue;
    const bool pile_wins = hp && (!ht || tp <= tt);
    ASSERT_NEAR(h.t, pile_wins ? tp : tt, 1e-3) << k;
    pile_hits += pile_wins, terrain_hits += !pile_wins;
  }
  EXPECT_GT(pile_hits, 2000);
  EXPECT_GT(terrain_hits, 2000);
}

TEST(SimRaycast, CulledPathEqualsTestingEveryObject) {
  for (Scenario sc : {Scenario::Loading, Scenario::Driving}) {
    Rng rng(5);
    Scene scene = make_scene(sc, rng, 60);
    const World& w = scene.world;
    const Vec3 o{scene.start_x, scene.start_y, w.surface_height(scene.start_x, scene.start_y) + 3};
    const RayContext ctx = w.prepare(o, 200, 0);
    for (int k = 0; k < 20000; ++k) {
      const Vec3 d = random_dir(rng, -0.6, 0.4);
      Hit a, b;
      const bool ha = w.raycast(ctx, o, d, 200, &a), hb = w.raycast_all(o, d, 200, &b);
      ASSERT_EQ(ha, hb) << k;
      if (ha) {
        ASSERT_NEAR(a.t, b.t, 1e-9) << k;
        ASSERT_EQ(a.material, b.material);
      }
    }
  }
}

// The objects a fan of rays can meet, found once per fan from its plane
// (World::fan_objects), give each ray of the fan what the azimuth bins give
// it (cast_objects): fans through objects (the dump target, posts, rocks)
// from a few metres away, tilted up to 20 deg about the line of sight, over
// elevations around the object, some reaching the vertical. Object hits
// must occur, or the test proves nothing.
TEST(SimRaycast, FanObjectsEqualTheAzimuthBins) {
  for (Scenario sc : {Scenario::Loading, Scenario::Driving}) {
    Rng rng(21);
    Scene scene = make_scene(sc, rng, 60);
    const World& w = scene.world;
    ASSERT_GT(w.object_count(), 3u);
    int object_hits = 0, rays = 0;
    for (int k = 0; k < 400; ++k) {
      // An origin a few metres from a random object, at sensor height.
      Vec3 c;
      double radius;
      w.bound_object(static_cast<size_t>(rng.integer(0, static_cast<int>(w.object_count()) - 1)), &c, &radius);
      const double a = rng.uniform(-M_PI, M_PI), dist = rng.uniform(radius + 1, radius + 25);
      const Vec3 o{c.x + dist * std::cos(a), c.y + dist * std::sin(a), w.surface_height(c.x, c.y) + rng.uniform(1.5, 4)};
      const RayContext ctx = w.prepare(o, 120, 0);
      // A fan through the object's centre (within its angular radius),
      // tilted about the line of sight, over elevations around it.
      const double az = a + M_PI + rng.uniform(-0.8, 0.8) * std::asin(std::min(1.0, radius / dist));
      const double e_c = std::atan2(c.z - o.z, dist);
      const Vec3 sight{std::cos(az), std::sin(az), 0};
      const Mat3 tilt = rot_z(az) * rot_x(rng.uniform(-0.35, 0.35)) * rot_z(-az);
      const Vec3 along = tilt * sight, up = tilt * Vec3{0, 0, 1};
      const double e_lo = e_c - rng.uniform(0.05, 0.8), e_hi = k % 10 == 0 ? 1.5707 : e_c + rng.uniform(0.05, 0.8);
      auto dir = [&](double e) { return std::cos(e) * along + std::sin(e) * up; };
      std::vector<World::FanObject> fan;
      w.fan_objects(ctx, o, along, up, dir(e_lo), dir(e_hi), &fan);
      for (int r = 0; r <= 32; ++r) {
        const double e = e_lo + (e_hi - e_lo) * r / 32;
        const Vec3 d = dir(e);
        const double t_max = rng.uniform(5, 120);
        Hit a_hit, b_hit;
        const bool ha = w.cast_fan_objects(fan, e, o, d, t_max, &a_hit), hb = w.cast_objects(ctx, o, d, t_max, &b_hit);
        ++rays;
        ASSERT_EQ(ha, hb) << k << " " << r;
        if (!ha) continue;
        ++object_hits;
        ASSERT_EQ(a_hit.t, b_hit.t) << k << " " << r;
        ASSERT_EQ(a_hit.material, b_hit.material);
      }
    }
    EXPECT_GT(object_hits, rays / 50) << scenario_name(sc);
  }
}

// A rising beam is cast only up to where it clears every static surface
// near the sensor: the bound is above the surface at every point of the
// square it covers, on a dug site.
TEST(SimRaycast, StaticTopBoundsTheSurfaceAround) {
  Rng rng(8);
  Scene scene = make_loading_scene(rng);
  World& w = scene.world;
  w.dig(scene.site.pile_x - 6, scene.site.pile_y, 0.2, 1.4, 1.3, w.ground_height(scene.site.pile_x - 6, scene.site.pile_y) + 0.5, 3.0);
  for (int k = 0; k < 50; ++k) {
    const double x = scene.site.pile_x + rng.uniform(-60, 60), y = scene.site.pile_y + rng.uniform(-60, 60);
    const double radius = rng.uniform(5, 90), top = w.static_top(x, y, radius);
    for (int j = 0; j < 200; ++j) {
      const double px = x + rng.uniform(-radius, radius), py = y + rng.uniform(-radius, radius);
      if (px < w.terrain.x0() || py < w.terrain.y0() || px > w.terrain.x1() || py > w.terrain.y1()) continue;
      ASSERT_GE(top, w.surface_height(px, py)) << k << " " << j;
    }
  }
  w.underground = true;
  EXPECT_TRUE(std::isinf(w.static_top(0, 0, 10)));
}

// A column's beams cast from the bound the beam below sets (fans) must
// return what casting every beam from the sensor returns: lidars tilted
// up to ~9 deg and moving during the sweep, around a pile dug into, on the
// demo and paper lidars, some near the terrain's edge. Noise on, so equal
// points also mean equal random
// draws, i.e. the same hits and misses throughout.
TEST(SimRaycast, LidarFansEqualCastingEveryBeam) {
  Rng rng(12);
  Scene scene = make_loading_scene(rng);
  World& w = scene.world;
  const double px = scene.site.pile_x, py = scene.site.pile_y;
  for (int k = 0; k < 6; ++k)  // bucket-sized cuts into the face
    w.dig(px - 6 + rng.uniform(-1, 1), py + rng.uniform(-3, 3), rng.uniform(-0.5, 0.5), 1.4, 1.3,
          w.ground_height(px - 6, py) + rng.uniform(0.2, 1.5), 3.0);
  LidarSpec paper;
  paper.channels = 64, paper.vfov_min_deg = -22.5, paper.vfov_max_deg = 22.5, paper.columns = 1024;
  paper.max_range = 120;
  int bounded_sweeps = 0;
  size_t points = 0;
  for (int trial = 0; trial < 24; ++trial) {
    const LidarSpec spec = trial % 3 == 2 ? paper : LidarSpec{};
    const double r = rng.uniform(8, 25), a = rng.uniform(-M_PI, M_PI);
    double x = px + r * std::cos(a), y = py + r * std::sin(a);
    if (trial % 4 == 3)  // near the terrain's edge, where missing beams leave its footprint
      x = w.terrain.x1() - rng.uniform(5, 60), y = rng.uniform(w.terrain.y0() + 5, w.terrain.y1() - 5);
    const Vec3 o{x, y, w.surface_height(x, y) + rng.uniform(2.0, 4.0)};
    const double yaw = rng.uniform(-M_PI, M_PI), pitch = rng.uniform(-0.15, 0.15), roll = rng.uniform(-0.15, 0.15);
    const Vec3 v{rng.uniform(-3, 3), rng.uniform(-3, 3), 0};
    auto pose_at = [&](double dt) { return Pose{rot_ypr(yaw + 0.4 * dt, pitch, roll), o + dt * v}; };
    std::vector<LidarPoint> fans, every;
    Rng r1(trial), r2(trial);
    lidar_sweep(spec, w, pose_at, 0, r1, &fans, true);
    lidar_sweep(spec, w, pose_at, 0, r2, &every, false);
    ASSERT_EQ(fans.size(), every.size()) << trial;
    for (size_t i = 0; i < fans.size(); ++i) {
      ASSERT_EQ(fans[i].ring, every[i].ring) << trial << " " << i;
      ASSERT_EQ(fans[i].t, every[i].t) << trial << " " << i;
      ASSERT_NEAR(fans[i].x, every[i].x, 1e-4) << trial << " " << i;
      ASSERT_NEAR(fans[i].y, every[i].y, 1e-4) << trial << " " << i;
      ASSERT_NEAR(fans[i].z, every[i].z, 1e-4) << trial << " " << i;
    }
    points += fans.size();
    bounded_sweeps += std::isfinite(w.fan_slope(o));
  }
  EXPECT_GT(points, 100000u);
  EXPECT_EQ(bounded_sweeps, 24);  // the bound was in use, not skipped
}

// A beam that leaves the terrain's footprint without a hit bounds the beam
// above it only up to where it left: a lidar 0.3 m inside the edge y = 0,
// rolled 10 deg so that its up axis leans away from the edge, over ground
// at -2 m that ramps up to +3 m from x = 10 to 20 m. The -10 deg beam
// leaves the footprint at ~10 m without a hit; the level beam above it hits
// the ramp at ~18 m, which a bound taken from the lower beam's full range
// would have skipped.
TEST(SimRaycast, LidarFanBoundStopsAtTheTerrainEdge) {
  World w;
  w.terrain = Heightfield(0, -20, 0.5, 201, 41, -2.f);
  for (int j = 0; j < w.terrain.ny(); ++j)
    for (int i = 0; i < w.terrain.nx(); ++i) {
      const double x = i * 0.5;
      w.terrain.set(i, j, static_cast<float>(-2 + 0.5 * std::clamp(x - 10, 0.0, 10.0)));
    }
  w.finalize();
  ASSERT_LT(w.fan_slope({2, -0.3, 2}) * std::tan(0.175), 0.9);  // the bound applies at this tilt
  LidarSpec spec;
  spec.channels = 2, spec.vfov_min_deg = -10, spec.vfov_max_deg = 0, spec.columns = 64;
  spec.range_noise = 0, spec.dropout = 0, spec.min_range = 0.1;
  const Pose pose{rot_x(0.175), {2, -0.3, 2}};
  std::vector<LidarPoint> fans, every;
  Rng r1(1), r2(1);
  lidar_sweep(spec, w, [&](double) { return pose; }, 0, r1, &fans, true);
  lidar_sweep(spec, w, [&](double) { return pose; }, 0, r2, &every, false);
  bool level_beam_on_ramp = false;
  for (const LidarPoint& p : every) level_beam_on_ramp |= p.ring == 1 && std::abs(p.y) < 0.5 && p.x > 14 && p.x < 17;
  EXPECT_TRUE(level_beam_on_ramp);
  ASSERT_EQ(fans.size(), every.size());
  for (size_t i = 0; i < fans.size(); ++i) {
    EXPECT_EQ(fans[i].ring, every[i].ring) << i;
    EXPECT_NEAR(fans[i].x, every[i].x, 1e-4) << i;
  }
}

// Flat ground plus a post: every return of a static lidar against the
// analytic first intersection of its own beam.
void check_sweep_noise(double sigma) {
  World w = testing::flat_world();
  w.cylinders.push_back({12, 3, 0.8, 0, 4, Material::DumpTarget});
  w.finalize();
  LidarSpec spec;
  spec.range_noise = sigma, spec.dropout = 0;
  const Pose pose{rot_z(0.3), {0, 0, 2.5}};
  Rng rng(9);
  std::vector<LidarPoint> pts;
  lidar_sweep(spec, w, [&](double) { return pose; }, 0, rng, &pts);
  ASSERT_GT(pts.size(), 2000u);
  double sum = 0, sum2 = 0, largest = 0;
  int on_post = 0;
  for (const LidarPoint& p : pts) {
    const double range = std::sqrt(double(p.x) * p.x + double(p.y) * p.y + double(p.z) * p.z);
    const Vec3 dir_s = (1.0 / range) * Vec3{p.x, p.y, p.z};
    // The beam direction is exact up to float rounding of the stored point.
    const double el = lidar_elevation(spec, p.ring);
    EXPECT_NEAR(dir_s.z, std::sin(el), 1e-5 + 3 * sigma / range);
    const Vec3 dw = pose.rotate(dir_s), o = pose.t;
    double ref = dw.z < 0 ? -o.z / dw.z : 1e9;  // ground plane z = 0
    Hit h;
    if (ray_cylinder(w.cylinders[0], o, dw, 0, ref, &h)) ref = h.t, ++on_post;
    const double e = range - ref;
    sum += e, sum2 += e * e, largest = std::max(largest, std::abs(e));
    EXPECT_GE(p.t, 0.f);
    EXPECT_LT(p.t, 0.1f);
  }
  EXPECT_GT(on_post, 20);
  const double n = static_cast<double>(pts.size()), mean = sum / n, rms = std::sqrt(sum2 / n);
  if (sigma == 0) {
    EXPECT_LT(rms, 2e-4);  // float storage only
  } else {
    EXPECT_NEAR(mean, 0, 4 * sigma / std::sqrt(n));
    EXPECT_NEAR(rms, sigma, 0.05 * sigma);
    // Rng::bounded_normal ends at 1020 / sqrt(43690) = 4.88 sigma (plus float storage).
    EXPECT_LE(largest, 4.88 * sigma + 2e-4);
    EXPECT_GT(largest, 3 * sigma);
  }
}

TEST(SimRaycast, LidarRangeErrorIsConfiguredNoiseOnly) {
  check_sweep_noise(0.0);
  check_sweep_noise(0.03);
}

}  // namespace
}  // namespace sensvla::sim
