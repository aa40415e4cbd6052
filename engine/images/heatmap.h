// Top-down coverage maps (apps/README.md: heatmap.png, sensor_<i>.png, before/after.png).
//
// An orthographic render (local frame, +y up = north) over the world's bounding box, or for
// sensor_<i>.png over the frame of what that sensor reaches (engine/README.md, "Images"): one
// first-hit ray per map pixel along −Z from above the scene, each pixel coloured by the task
// point it hits (the field, apps/README.md), lightly Lambert-shaded by the surface normal, with
// dark lines where the surface height jumps (building outlines). On top: each sensor's footprint
// (the outline of the surface pixels whose hit point lies in its D_E), its marker with its
// index and an arrow along the horizontal part of its boresight, optional sensor paths, a
// colour bar or legend, a scale bar and a title with H and the covered fraction.
//
// Image layout (pixels, at decoration scale u = clamp(max(map_w, map_h) / 1024, 1, 2)):
//   width  = kMarginLeft u + map_w + kMarginRight u
//   height = kMarginTop u + max(map_h, kMinPanelHeight u) + kMarginBottom u
// with map_w = ceil(Δx / resolution), map_h = ceil(Δy / resolution) over the bounding box of
// the kept triangles; resolution = output.heatmap.resolution, or auto: the longer side 2048 px.
// A sensor map: its frame at 600 px on the longer side, its panel at least 660 u high.
#pragma once

#include <array>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "engine/base/palette.h"
#include "engine/coverage/evaluator.h"
#include "engine/world/scene.h"
#include "engine/world/task_points.h"
#include "occlusion/occlusion.h"

namespace flashcov {

// Margins around the map at u = 1 (pixels), and the smallest height of the legend panel.
inline constexpr int kMarginLeft = 16;
inline constexpr int kMarginRight = 340;
inline constexpr int kMarginTop = 64;
inline constexpr int kMarginBottom = 64;
inline constexpr int kMinPanelHeight = 420;
inline constexpr int kAutoLongestSide = 2048;  // resolution auto: the map's longer side
// Limits on the whole image: beyond them the resolution is an input error, not out-of-memory.
inline constexpr int kMaxImageSide = 16384;
inline constexpr double kMaxImagePixels = 64e6;

struct HeatmapLayout {
  double resolution = 0;  // m per map pixel
  int map_width = 0, map_height = 0;
  double ui = 1;                                 // decoration scale u
  int left = 0, top = 0, right = 0, bottom = 0;  // margins (px)
  int panel_height = 0;                          // max(map_height, kMinPanelHeight u)
  int image_width = 0, image_height = 0;
  double x0 = 0, y1 = 0;  // local x of the map's left edge, local y of its top edge

  // Centre of map pixel (column c, row r) in local coordinates (x, y).
  double PixelX(int c) const { return x0 + (c + 0.5) * resolution; }
  double PixelY(int r) const { return y1 - (r + 0.5) * resolution; }
  // Image pixel (column, row) over the local point (x, y); may lie outside the map.
  std::array<int, 2> ImagePixel(double x, double y) const;
  // The same as sub-pixel image coordinates (pixel centres at integers).
  std::array<double, 2> ImagePoint(double x, double y) const;
};

// The layout of a scene's maps. InputError (scene file, output.heatmap.resolution) when the
// image would exceed kMaxImageSide px per side or kMaxImagePixels.
HeatmapLayout ComputeHeatmapLayout(const Scene& scene, const World& world);

inline constexpr std::uint32_t kNoPoint = 0xFFFFFFFFu;

// A map pixel's first hit as the processes of a world held in parts compare them: the nearest
// t, ties to the lowest triangle (the whole world's kept-triangle index); t = +inf and
// triangle = INT32_MAX for none. The layout of MPI's MPI_FLOAT_INT, whose MINLOC is this order.
struct NearestKey {
  float t;
  std::int32_t triangle;
};

// The processes among which a world held in parts draws its maps (apps/README.md, "mpirun"):
// every process calls each step in the same order. Each exchange is an agreement first
// (Peers::Agree with no failure), so that a process that failed before it stops the others there.
// The defaults go through AllGather; a transport may do better.
class MapPeers : public Peers {
 public:
  // Whether this process draws the maps (the others only take part).
  virtual bool Root() const = 0;
  // keys[i] becomes the least of every process's keys[i] (NearestKey's order).
  virtual void NearestOfAll(std::vector<NearestKey>& keys) const;
  // Each value becomes the least (greatest) of every process's.
  virtual void MinOfAll(std::vector<double>& values) const;
  virtual void MaxOfAll(std::vector<double>& values) const;
  // On the root, each byte becomes the bitwise or of every process's; elsewhere unchanged.
  virtual void OrToRoot(std::vector<std::uint8_t>& bytes) const;
};

// The first hits of the map's rays, shared by every map of one scene (they do not depend on
// the sensors): per map pixel (row-major) the task point hit, its height and its shade.
// On a part of the world (World::part, with MapPeers): `point` is the part's own task point where
// it holds the point hit and kNoPoint elsewhere, `z` is every process's, and `shade` holds
// only on the root (the pixels a process does not own have 0 elsewhere).
struct MapHits {
  HeatmapLayout layout;
  std::vector<std::uint32_t> point;  // task point, kNoPoint for no hit
  std::vector<float> z;              // local height of the hit (NaN for no hit)
  std::vector<std::uint8_t> shade;   // Lambert factor in percent, 100 on a horizontal surface
  double Shade(std::size_t pixel) const { return shade[pixel] / 100.0; }
};

// Casts the map's rays (parallel over row blocks; deterministic for any thread count).
MapHits ComputeMapHits(const Scene& scene, const World& world, const RayScene& rays);
// The same over any layout (a per-sensor map's frame). A pixel's hit is the nearest, ties to
// the lowest triangle (RayScene::IntersectTiesToLowest), so that the parts of a world agree
// with the whole: with `peers`, `world` is this process's part, its BVH `rays`, and every
// process calls it with the same layout.
MapHits ComputeMapHits(const World& world, const RayScene& rays, const HeatmapLayout& layout,
                       const MapPeers* peers = nullptr);

// A sensor's footprint on a map: the map pixels whose surface hit lies in its D_E, the set whose
// outline the maps draw. `mask` (row-major, width × height) is 1 at those pixels and 0 elsewhere
// in the box of map columns [x, x + width) and rows [y, y + height), which holds every one of
// them; an empty box when there is none.
struct FootprintPixels {
  int x = 0, y = 0, width = 0, height = 0;
  std::vector<std::uint8_t> mask;
};
// Every sensor's footprint on `hits` (the sensors side by side; the same for any thread count).
std::vector<FootprintPixels> MapFootprintPixels(const Scene& scene,
                                                const std::vector<PlacedSensor>& placed,
                                                const MapHits& hits);

// The task point hit on kept triangle `triangle` at Embree barycentrics (u, v) and local point
// `p`: the triangle's only point, or with max_edge the subdivision leaf containing the hit
// (found by descending the 1 → 4 split in barycentric coordinates; a leaf scan with a 3D
// barycentric test, nearest when none contains it, when the leaf count is not 4^d).
std::uint32_t TaskPointAtHit(const World& world, std::uint32_t triangle, double u, double v,
                             const Vec3& p);

struct HeatmapRequest {
  HeatmapRequest(const Scene& s, const World& w, const RayScene& r,
                 const std::vector<SensorSpec>& specs, const Evaluation& e)
      : scene(s), world(w), rays(r), sensors(specs), evaluation(e) {}
  const Scene& scene;
  const World& world;
  const RayScene& rays;
  const std::vector<SensorSpec>& sensors;  // file coordinates (the poses evaluated)
  const Evaluation& evaluation;            // of `sensors`
  HeatmapField field = HeatmapField::kOverview;
  std::string title;     // first words of the title line, e.g. the scene file name
  int only_sensor = -1;  // ≥ 0: the map of one sensor (sensor_<i>.png)
  // Sensor paths in file coordinates, one polyline per sensor (optimizer's after.png).
  const std::vector<std::vector<Vec3>>* paths = nullptr;
  // Precomputed first hits (evaluate renders several maps of one scene); null: cast here.
  const MapHits* hits = nullptr;
  // Also keep the image's pixels (HeatmapImage::rgb), for a library front end.
  bool keep_rgb = false;
  // A world held in parts: `world` and `rays` are this process's part and its BVH, `evaluation`
  // its part's (with the whole world's sums), `hits` (if set) its ComputeMapHits with these
  // peers, and every process calls RenderHeatmap or RenderMaps alike. The root gets the maps
  // (RenderMaps: one after another, to its `emit`), the others an empty PNG (nothing). The
  // images are the whole world's, byte for byte.
  const MapPeers* peers = nullptr;
};

// What the legend shows, for tests and callers: a continuous colour bar (lo … hi, tick labels
// at fractions of the bar) or discrete entries.
struct HeatmapLegend {
  std::string heading;
  bool continuous = false;
  bool has_range = false;           // false when no point has a value (nothing seen)
  double lo = 0, hi = 0;            // data range of the colour bar
  std::vector<double> tick_values;  // first = lo, last = hi
  std::vector<std::string> tick_labels;
  double ramp_top = 1;               // < 1: the overview's shortened ramp (OverviewRampColour)
  std::string note;                  // under the colour bar
  std::vector<std::string> entries;  // discrete entries, in drawing order
  std::vector<Rgb> entry_colours;
};

struct HeatmapImage {
  std::string png;
  // With HeatmapRequest::keep_rgb: the pixels of the PNG, layout.image_height rows of
  // layout.image_width pixels, each R, G, B; empty otherwise.
  std::vector<std::uint8_t> rgb;
  HeatmapLayout layout;
  HeatmapLegend legend;
};

// One map: heatmap.png's view of the whole scene, or with only_sensor ≥ 0 that sensor's map.
HeatmapImage RenderHeatmap(const HeatmapRequest& request);
std::string RenderHeatmapPng(const HeatmapRequest& request);

// The maps of one evaluation, as evaluate writes them: heatmap.png (when `heatmap`) and every
// sensor_<i>.png (when `sensor_maps`). The first hits and the footprints are found once for all
// of them; the sensor maps are drawn side by side, a batch of a few per thread at a time. Each
// PNG goes to `emit` on the calling thread, heatmap.png first, then the sensors in order (the
// same bytes for any thread count); `progress` after each, with the maps done of the total.
using PngSink = std::function<void(const std::string& name, std::string png)>;
using MapProgressFn =
    std::function<void(const std::string& name, std::size_t done, std::size_t total)>;
struct MapTimes {
  double heatmap_s = 0;      // the shared first hits and footprints, and heatmap.png
  double sensor_maps_s = 0;  // the rest
};
MapTimes RenderMaps(const HeatmapRequest& request, bool heatmap, bool sensor_maps,
                    const PngSink& emit, const MapProgressFn& progress = {});

// The coverage field's colour of a value on a bar lo … hi (the ramp of coverage.ply).
Rgb CoverageFieldColour(double value, double lo, double hi);
// The overview field's colour of a covered point: the coverage ramp up to kOverviewRampTop.
Rgb OverviewRampColour(double value, double lo, double hi);
// The k field's colour (k = 0: kZeroKColour).
Rgb KColour(int k);

}  // namespace flashcov
