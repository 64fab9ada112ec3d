// The simulated world: terrain or tunnel, a diggable material pile, dump
// targets, rocks, posts; ray casting against all of it for the lidars and
// cameras, and per-cell queries (height, class) for the BEV ground truth.
//
// Coordinates are the world frame, which is also the `odom` frame of the
// recording (z up, metres). Two kinds of scene share this class:
//  - surface: a terrain heightfield with sun and sky, a pile, dump targets,
//    berms (part of the terrain) and rocks;
//  - underground: a tunnel whose centreline is a polyline sampled from a
//    random spline; walls, floor (z = 0) and an arched ceiling are computed
//    in each segment's own (s along, u left, z) coordinates, so a ray walks
//    from segment to segment through the mitred joints; side galleries
//    (junctions) are boxes entered through an opening in a wall.
#pragma once

#include <array>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "sim/geometry.h"
#include "sim/heightfield.h"

namespace sensvla::sim {

// Surface class; also the class id written into /ground_truth/bev.
enum class Material : uint8_t { None = 0, Ground = 1, Pile = 2, Wall = 3, DumpTarget = 4, Rock = 5 };
const char* material_name(Material m);
// Lidar reflectivity in [0, 1] of each class (drives intensity).
double reflectivity(Material m);

struct Hit {
  double t = 0;
  Vec3 normal;  // unit, facing the ray
  Material material = Material::None;
};

// Solid box rotated by `yaw` about z, resting at its centre position.
struct Box {
  Vec3 centre;
  double yaw = 0;
  Vec3 half;  // half extents along its own axes
  Material material = Material::DumpTarget;
};
struct Sphere {
  Vec3 centre;
  double radius = 1;
  Material material = Material::Rock;
};
// Vertical cylinder from z0 to z1.
struct Cylinder {
  double x = 0, y = 0, radius = 0.3, z0 = 0, z1 = 3;
  Material material = Material::DumpTarget;
};

// Exact first intersections (t in [t_min, t_max]); the tests hold them
// against hand-solved geometry.
bool ray_box(const Box& b, const Vec3& o, const Vec3& d, double t_min, double t_max, Hit* hit);
// The same with (c, s) = (cos, sin) of b.yaw given.
bool ray_box(const Box& b, double c, double s, const Vec3& o, const Vec3& d, double t_min, double t_max, Hit* hit);
bool ray_sphere(const Sphere& s, const Vec3& o, const Vec3& d, double t_min, double t_max, Hit* hit);
bool ray_cylinder(const Cylinder& c, const Vec3& o, const Vec3& d, double t_min, double t_max, Hit* hit);

struct TunnelSegment {
  double ax = 0, ay = 0;   // start vertex
  double ex = 1, ey = 0;   // unit direction; left normal is (-ey, ex)
  double length = 0;
  double s_start = 0;      // arc length of the start vertex along the centreline
  double half_width = 3, height = 5;
  double arch = 0.05;      // ceiling z = height - arch * u^2
  double max_ = 1, may = 0;  // mitre normal at the start (points forward)
  double mbx = 1, mby = 0;    // mitre normal at the end
  int branch = -1;            // side gallery opening in this segment's wall
  double mitre_a = 0, mitre_b = 0;  // the mitre planes' constants: p.m_a = mitre_a at the start, p.m_b = mitre_b at the end
};
struct TunnelBranch {
  int segment = 0;
  int side = 1;                     // +1 left wall, -1 right wall
  double s0 = 0, s1 = 0;            // opening, as centreline arc length
  double ox = 0, oy = 0;            // mouth centre on the wall line
  double ex = 0, ey = 0;            // into the gallery
  double length = 10, half_width = 2.5, height = 4;
};

class Tunnel {
 public:
  // Builds segments from centreline vertices (x, y) with per-vertex widths
  // and heights (one per segment); mitre normals bisect adjacent directions.
  void build(const std::vector<double>& xs, const std::vector<double>& ys, const std::vector<double>& half_widths,
             const std::vector<double>& heights, double arch);
  // A side gallery opening in the wall of `segment` (centred on it), `width` wide.
  void add_branch(int segment, int side, double width, double length, double height);

  const std::vector<TunnelSegment>& segments() const { return segments_; }
  const std::vector<TunnelBranch>& branches() const { return branches_; }
  double length() const;
  // Segment holding (x, y) between its mitre planes, searched outwards from
  // `hint`; -1 when outside every segment's slab.
  int locate(double x, double y, int hint) const;
  // Centreline coordinates: arc length s and signed lateral offset u (left +).
  void to_centreline(double x, double y, int segment, double* s, double* u) const;
  // Point on the centreline at arc length s, with the unit tangent.
  void at_arclength(double s, double* x, double* y, double* tx, double* ty) const;
  // Inside the drivable corridor of the main tunnel (|u| < half width).
  bool inside(double x, double y, int hint, double margin = 0) const;

  bool raycast(const Vec3& o, const Vec3& d, int segment, double t_max, Hit* hit) const;
  // Rays from one origin that all went straight through segments `segment`
  // up to (not including) some segment r: straight through a segment means
  // inside its corridor where the ray entered and where it left through a
  // mitre. Those are convex conditions on the direction (the cross-section
  // is convex), so every ray whose direction is a positive combination of
  // theirs goes straight through the same segments, and its walk may start
  // at r (`resume`), entering where it crosses r's first mitre. *straight
  // receives the first segment this ray did not go straight through (n or
  // -1 when it left the tunnel through a portal); a ray cast from scratch
  // passes resume = segment. Cameras and lidar fans cast the rays that
  // bound a block of pixels or a column's beams first (docs/sim.md).
  bool raycast(const Vec3& o, const Vec3& d, int segment, int resume, double t_max, Hit* hit, int* straight) const;
  // The segment where rays with straight-through ends a and b (each from
  // raycast() above, cast from `segment`) may both resume: the nearer end
  // when both went the same way along the tunnel, else `segment`.
  static int shared_run(int segment, int a, int b) {
    if (a >= segment && b >= segment) return a < b ? a : b;
    if (a <= segment && b <= segment) return a > b ? a : b;
    return segment;
  }
  // The same walk solving walls, floor and arch in every segment crossed
  // (raycast() skips them where the ray passes straight through): the
  // reference the tests hold that shortcut to.
  bool raycast_reference(const Vec3& o, const Vec3& d, int segment, double t_max, Hit* hit) const;

 private:
  bool walk(const Vec3& o, const Vec3& d, int segment, int resume, double t_max, bool pass_through, Hit* hit,
            int* straight) const;
  bool raycast_branch(const TunnelBranch& b, const Vec3& o, const Vec3& d, double t_in, double t_max, Hit* hit) const;
  std::vector<TunnelSegment> segments_;
  std::vector<TunnelBranch> branches_;
  uint64_t id_ = 0;  // a new one per build(): names this geometry in the walk's per-thread cache
};

// Per-frame acceleration: objects binned by azimuth as seen from an origin,
// so each ray tests only the few objects in its direction.
struct RayContext {
  static constexpr int kBins = 256;
  Vec3 origin;
  int segment = -1;  // tunnel segment of the origin
  std::array<std::vector<uint16_t>, kBins> bins;
  // Per bin, a lower bound of the distance from the origin to any of its
  // objects (m): a ray whose static hit is nearer skips the bin's objects.
  std::array<double, kBins> nearest;
  // Per bin, bounds on the slope (rise over horizontal run, from the
  // origin) of every point of its objects: a ray steeper than the highest
  // or shallower than the lowest skips them (the lidar's upper beams).
  std::array<double, kBins> slope_max, slope_min;
};

struct World {
  bool underground = false;
  Heightfield terrain;     // surface scenes; empty underground (floor z = 0)
  // Absolute heights (terrain + material); empty if none. Its vertices sit
  // on the terrain's vertices and cell midpoints, so over its footprint it
  // holds the terrain exactly where no material lies, and there the static
  // scene is the pile alone (the terrain is not cast under it).
  Heightfield pile;
  double pile_repose = 0.65;  // rad, angle of repose of the material
  Tunnel tunnel;
  std::vector<Box> boxes;
  std::vector<Sphere> spheres;
  std::vector<Cylinder> cylinders;
  Vec3 sun_dir{0.4, 0.3, 0.8};  // unit, towards the sun (surface scenes)
  double dust = 0.002;          // extinction per metre for the cameras
  std::string dump_name = "hopper";

  // Static BEV layer: per 0.2 m cell the class and top height of everything
  // that does not change (objects, tunnel walls); built by finalize().
  double layer_x0 = 0, layer_y0 = 0, layer_cell = 0.2, layer_inv_cell = 5;  // inv: 1 / cell, by finalize()
  int layer_nx = 0, layer_ny = 0;
  std::vector<uint8_t> layer_class;
  std::vector<float> layer_top;
  std::vector<double> box_cos, box_sin;  // of each box's yaw, by finalize()
  // Each object's bounding sphere (bound_object()) as centre x, y, z and
  // squared radius with a millimetre to spare, by finalize(): a ray whose
  // line passes outside it cannot hit the object (cast_objects()).
  std::vector<std::array<double, 4>> object_spheres;

  // Call once after the scene is assembled.
  void finalize();

  // Height of the ground the wheels stand on (terrain or floor, plus pile).
  double surface_height(double x, double y) const;
  // Bare ground (no pile).
  double ground_height(double x, double y) const;
  double pile_material(double x, double y) const;  // pile thickness at (x, y), m

  // Per-cell BEV query: bare ground height, top height, class.
  void classify(double x, double y, int segment_hint, double* ground, double* top, Material* cls) const;
  // classify() at n points (x[i], y[i]), with what it reads of the world
  // copied once for the loop (the BEV labels: one call per row of cells).
  void classify_many(int n, const double* x, const double* y, double* ground, double* top, Material* cls) const;

  RayContext prepare(const Vec3& origin, double range, int segment_hint) const;
  // A context for cast_static() alone (no object bins): the cameras, which
  // cast objects over their pixel rectangles instead.
  RayContext prepare_static(const Vec3& origin, int segment_hint) const;
  bool raycast(const RayContext& ctx, const Vec3& o, const Vec3& d, double t_max, Hit* hit) const;
  // The two halves of raycast(): the static scene (terrain, pile, tunnel),
  // and the objects of the ray's azimuth bin nearer than t_max. raycast()
  // is cast_static() followed by cast_objects() up to the static hit. The
  // lidar calls them apart (sensors.cpp, its static casts bounded by fans);
  // the cameras call cast_static() alone and cast objects over each one's
  // pixel rectangle (camera.cpp).
  bool cast_static(const RayContext& ctx, const Vec3& o, const Vec3& d, double t_max, Hit* hit) const;
  // The same from t_min on, for a heightfield scene (fan_slope() finite)
  // where a lower ray of a fan bounds where this one can first hit; the
  // tunnel, where fan_slope() is infinite, is always cast from 0.
  bool cast_static(const RayContext& ctx, const Vec3& o, const Vec3& d, double t_min, double t_max, Hit* hit) const;
  // The same, with the tunnel walk resumed at segment `resume` and the
  // ray's straight-through end written to *straight (Tunnel::raycast());
  // resume = ctx.segment casts from scratch. Above ground both mean nothing.
  bool cast_static(const RayContext& ctx, const Vec3& o, const Vec3& d, double t_min, double t_max, Hit* hit,
                   int resume, int* straight) const;
  // Fans of rays: rays from one origin in one plane through it and an
  // "up" axis, tilted by alpha from the vertical. Over terrain and pile a
  // fan's lower ray meets the static scene no farther along the fan's
  // horizontal than any ray above it does, as long as the surface's slope
  // bound times tan(alpha) stays below 1 (docs/sim.md, "Fans of rays"); a
  // ray that misses bounds the rays above it up to where it leaves the
  // terrain's footprint (fan_extent()). fan_slope(o) is that slope bound,
  // or infinity where the rule does not hold: in a tunnel, or for an origin
  // o off the terrain.
  double fan_slope(const Vec3& o) const;
  // Whether the rule holds for fans from o whose up axis is the unit vector
  // `up`: fan_slope(o) * tan(alpha) < 0.9, alpha the up axis's tilt.
  bool fan_bounded(const Vec3& o, const Vec3& up) const;
  // An upper bound on the static scene's height within `radius` (square) of
  // (x, y): terrain and pile; infinity underground (the tunnel's roof).
  double static_top(double x, double y, double radius) const;
  // The t (<= t_max) at which o + t d leaves the terrain's footprint.
  double fan_extent(const Vec3& o, const Vec3& d, double t_max) const;
  bool cast_objects(const RayContext& ctx, const Vec3& o, const Vec3& d, double t_max, Hit* hit) const;
  // Objects a fan of rays can meet (a lidar column): rays from o with
  // directions cos(e) along + sin(e) up, |e| < 90 deg (along and up
  // orthonormal), from d_low to d_high (its lowest and highest rays). Each
  // object whose bounding sphere the fan's plane cuts comes with the
  // elevations [e_lo, e_hi] that see the cut, in index order (the order
  // cast_objects() tests them). Objects are looked up in the bins of ctx
  // that the fan's azimuths span, so o is within the bins' margin of
  // ctx.origin, as for cast_objects().
  struct FanObject {
    uint16_t index;
    double e_lo, e_hi;
  };
  void fan_objects(const RayContext& ctx, const Vec3& o, const Vec3& along, const Vec3& up, const Vec3& d_low,
                   const Vec3& d_high, std::vector<FanObject>* out) const;
  // What cast_objects() returns for the fan's ray at elevation e (direction
  // d), testing only the objects of `fan` whose elevations hold e.
  bool cast_fan_objects(const std::vector<FanObject>& fan, double e, const Vec3& o, const Vec3& d, double t_max,
                        Hit* hit) const;
  // Without a context: tests every object (reference path for the tests).
  bool raycast_all(const Vec3& o, const Vec3& d, double t_max, Hit* hit) const;

  // Objects (boxes, then spheres, then cylinders) and a bounding sphere of each.
  size_t object_count() const { return boxes.size() + spheres.size() + cylinders.size(); }
  void bound_object(size_t index, Vec3* centre, double* radius) const;
  // The nearest hit below t_max on object `index` alone (a camera casts the
  // pixels of each object's bounds, see camera.cpp).
  bool raycast_object(size_t index, const Vec3& o, const Vec3& d, double t_max, Hit* hit) const;

  // Shaves pile material above z = cut_z inside the rectangle centred at
  // (cx, cy) with the given yaw and half sizes, removing at most max_volume
  // (m^3); returns the volume removed.
  double dig(double cx, double cy, double yaw, double half_len, double half_width, double cut_z, double max_volume);

 private:
  bool raycast_static(const Vec3& o, const Vec3& d, double t_min, double t_max, int segment, Hit* hit) const;
  void rasterise_layer();
};

}  // namespace sensvla::sim
