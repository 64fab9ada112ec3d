// Ray-cast RGB cameras (camera.cpp): Lambertian shading with per-material
// albedo, a procedural texture, sun + sky light or headlights, dust as
// exponential fog, luminance noise, an sRGB-like curve. Two renderers share
// everything but how the static scene is found: render_camera_exact()
// casts every pixel; render_camera() casts a refined lattice and fills
// smooth blocks from the corners' tangent planes.
//
// Cameras use the ROS optical frame (z forward, x right, y down) and the
// pinhole model of their CameraInfo: pixel (u, v) with integer coordinates
// at pixel centres, u = fx * x / z + cx, cx = (width - 1) / 2.
#pragma once

#include <cstdint>
#include <vector>

#include "sim/presets.h"
#include "sim/rng.h"
#include "sim/world.h"

namespace sensvla::sim {

struct Intrinsics {
  int width = 0, height = 0;
  double fx = 0, fy = 0, cx = 0, cy = 0;
};
Intrinsics camera_intrinsics(const CameraSpec& spec);

// A light source: headlights underground (the sun lights surface scenes).
struct Spot {
  Vec3 position, direction;  // world frame, direction unit
  double cos_half = 0.7;     // cone half-angle cosine
  double power = 60;         // irradiance at 1 m on axis (relative units)
};

// Whether a spot can light nothing the camera sees: every visible point is
// in front of the image plane, and the whole cone lies behind it when its
// apex does and its axis is at least 90 deg + its half-angle from the
// optical axis (the front camera and the reversing lights, the rear camera
// and the headlights). Both renderers leave such spots out.
bool spot_behind_camera(const Spot& s, const Pose& world_from_optical);

// Per-pixel ground truth of one frame, from the very hits its pixels were
// shaded with (the lattice renderer's filled pixels carry their filled
// hits), so a label never disagrees with the image it belongs to.
struct CameraLabels {
  int width = 0, height = 0;
  std::vector<uint8_t> cls;  // (height, width) Material id; 0 (None) where the ray met nothing: sky, a portal, > 400 m
  std::vector<float> depth;  // (height, width) optical z of the hit (m, along the camera axis); 0 where cls is 0
  void reset(int w, int h);  // sized, every pixel nothing hit
};

// Renders (height, width, 3) 8-bit RGB into *rgb. Objects
// (boxes, spheres, cylinders) are ray cast at every pixel. The static scene
// (terrain, pile, tunnel) is cast exactly on a lattice of 8 x 8 pixel blocks
// whose corners are refined to 4 x 4, 2 x 2 and then single pixels wherever
// the corners disagree (a miss beside a hit, another material, or a corner
// off the plane of another; stricter for the 8 x 8 blocks, which only fill
// on near-planar ground); inside a block whose corners agree, each pixel's
// static hit is the weighted intersection of its ray with the corners'
// tangent planes. docs/sim.md gives the error against the exact image.
// *static_casts (optional) receives the number of pixels cast exactly.
// fans: a pixel column is a fan of rays (World::fan_bounded()), so over
// terrain and pile each exact cast starts where the nearest cast pixel
// below it in its column bounds its first hit; false casts from the camera
// (the same image; the tests hold the two equal).
// *labels (optional) receives the frame's CameraLabels; asking for them
// changes neither the image nor the noise drawn.
void render_camera(const CameraSpec& spec, const Pose& world_from_optical, const World& world,
                   const std::vector<Spot>& lights, int segment_hint, Rng& rng, std::vector<uint8_t>* rgb,
                   int* static_casts = nullptr, bool fans = true, CameraLabels* labels = nullptr);
// The same image with the full ray cast at every pixel: the reference for
// the tests and the benchmark. Both draw the sensor noise in the same order,
// so where their hits agree their pixels are identical.
void render_camera_exact(const CameraSpec& spec, const Pose& world_from_optical, const World& world,
                         const std::vector<Spot>& lights, int segment_hint, Rng& rng, std::vector<uint8_t>* rgb,
                         CameraLabels* labels = nullptr);

// How two RGB images of one size differ, per pixel by the largest channel
// difference: its mean (8-bit levels) and the share of pixels above
// `threshold` (how the lattice renderer is held to the exact one).
struct ImageDifference {
  double mean = 0, share_above = 0;
};
ImageDifference image_difference(const std::vector<uint8_t>& a, const std::vector<uint8_t>& b, int threshold);

// Eight views of the demo front camera (noise off) from a scene's start:
// headings 45 deg apart on a loading site, forward and back along a tunnel
// (with a headlight). The bench and the tests compare the two renderers on
// them, so their figures are of the same frames.
struct CameraView {
  CameraSpec spec;
  Pose world_from_optical;
  std::vector<Spot> lights;
};
std::vector<CameraView> camera_check_views(const World& world, double start_x, double start_y, double start_yaw);

}  // namespace sensvla::sim
