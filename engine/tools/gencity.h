// Procedural benchmark scenes (issue #6): a box city of a requested triangle count, a ground
// surface under an existing building mesh, and flash LiDAR poles for either.
//
// The city, centred on the origin, z up, metres:
//   * a square grid of G × G blocks of kBlockSide m, separated by streets of kStreetWidth m
//     (street centrelines every kBlockPeriod m; the outer ring of streets is full width);
//   * in each block kLotsPerSide × kLotsPerSide lots; one lot in kEmptyLotOneIn (on average)
//     is left empty, the others get one axis-aligned box building: footprint sides uniform in
//     [kFootprintMin, kFootprintMax] m at a random place inside the lot (kLotMargin m from its
//     edges), height kHeightMin + (kHeightMax − kHeightMin) u² (so most buildings are low);
//     a box is 4 walls + a roof (10 triangles, outward winding), open at the bottom, standing
//     on the ground at z = 0;
//   * a triangulated ground grid over the whole extent at z = 0 (streets are its strips
//     between blocks), cells of about kGroundCell m: G follows from N at the nominal density,
//     then the ground cell count is chosen so that the total is within about 1 % of N.
// Determinism: one splitmix64 stream per block, seeded from (seed, block); no standard
// distributions (they differ between standard libraries). The same options give the same
// mesh, byte for byte, on every platform.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "engine/world/mesh_io.h"
#include "sensors/types.h"

namespace flashcov {

// The city's fixed layout (documented in `flashcov gencity --help`).
inline constexpr double kStreetWidth = 16.0;                        // m, between blocks
inline constexpr double kBlockSide = 64.0;                          // m
inline constexpr double kBlockPeriod = kBlockSide + kStreetWidth;   // m, street spacing
inline constexpr int kLotsPerSide = 4;                              // 16 m lots
inline constexpr double kLotMargin = 1.0;                           // m
inline constexpr double kFootprintMin = 8.0, kFootprintMax = 14.0;  // m
inline constexpr double kHeightMin = 6.0, kHeightMax = 40.0;        // m
inline constexpr int kEmptyLotOneIn = 8;
inline constexpr double kGroundCell = 4.0;  // m, nominal
inline constexpr int kBoxTriangles = 10;
inline constexpr std::uint64_t kMinCityTriangles = 1000;
inline constexpr std::uint64_t kMaxCityTriangles = 500'000'000;

// splitmix64 (Steele, Lea, Flood 2014): small, fast, and the same everywhere.
class SplitMix64 {
 public:
  explicit SplitMix64(std::uint64_t seed) : state_(seed) {}
  std::uint64_t Next() {
    std::uint64_t z = (state_ += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
  }
  double Uniform() { return static_cast<double>(Next() >> 11) * 0x1.0p-53; }  // [0, 1)
  double Uniform(double lo, double hi) { return lo + (hi - lo) * Uniform(); }
  std::uint64_t Below(std::uint64_t n) { return n ? Next() % n : 0; }  // bias < 2^-40 for small n

 private:
  std::uint64_t state_;
};

struct CityOptions {
  std::uint64_t triangles = 1'000'000;  // target total N, in [kMinCityTriangles, kMaxCityTriangles]
  std::uint64_t seed = 1;
};

// What follows from N before any building is drawn.
struct CityLayout {
  int blocks_per_side = 1;  // G
  double half_extent = 0;   // the city covers [−half_extent, half_extent]² (m)
  // Street intersection (i, j), 0 ≤ i, j ≤ G, is at (Intersection(i), Intersection(j)).
  double Intersection(int i) const {
    return i * kBlockPeriod - 0.5 * blocks_per_side * kBlockPeriod;
  }
};

CityLayout PlanCity(const CityOptions& options);

struct GeneratedCity {
  CityLayout layout;
  RawMesh mesh;  // buildings first (10 triangles each, in block order), then the ground
  std::size_t buildings = 0;
  std::size_t ground_cells_x = 0, ground_cells_y = 0;
  std::size_t BuildingTriangles() const { return buildings * kBoxTriangles; }
};

GeneratedCity GenerateCity(const CityOptions& options);

// A pole-mounted sensor: where it stands and the point its boresight passes through.
struct PolePose {
  Vec3 position;
  Vec3 look_at;
};

struct PoleOptions {
  int count = 7;
  double height_m = 8.0;         // above the ground
  double look_distance_m = 6.0;  // horizontal distance to the look_at point on the ground
  std::uint64_t seed = 1;
};

// Poles at the `count` street intersections nearest the city centre (ties in a seeded order),
// each looking down one of its four streets (seeded). InputError when count exceeds (G + 1)².
std::vector<PolePose> CityPoles(const CityLayout& layout, const PoleOptions& options);

// ---------------------------------------------------------------------------------------------
// A ground for a building mesh without terrain (z up, metres), e.g. Linz LoD2.

struct GroundOptions {
  double cell_m = 5.0;          // ground grid cell
  double height_cell_m = 10.0;  // cell of the base-height map
  double margin_m = 20.0;       // the ground extends this far beyond the buildings' bounding box
};

// A height field under the buildings: each height cell takes the lowest building vertex in it
// (a building's lowest vertices are its base); empty cells (streets, squares, water) are filled
// from their neighbours, pass by pass; then a 3 × 3 minimum filter, so that the surface
// interpolated between cell centres never rises above a base vertex. Heights between cell
// centres are bilinear.
struct Rect {
  double min_x = 0, min_y = 0, max_x = 0, max_y = 0;
  double CentreX() const { return 0.5 * (min_x + max_x); }
  double CentreY() const { return 0.5 * (min_y + max_y); }
};

class Terrain {
 public:
  Terrain(const RawMesh& buildings, const GroundOptions& options);
  double HeightAt(double x, double y) const;
  const Rect& extent() const { return extent_; }        // the ground's (buildings + margin)
  const Rect& buildings() const { return buildings_; }  // the buildings' bounding box in x, y
  double buildings_min_z() const { return min_z_; }
  double buildings_max_z() const { return max_z_; }

 private:
  Rect extent_, buildings_;
  double min_z_ = 0, max_z_ = 0;
  double cell_ = 1;
  std::size_t nx_ = 1, ny_ = 1;
  std::vector<double> height_;  // nx_ × ny_ cell-centre heights, row-major in y
};

// The ground grid over the terrain's extent, cells of about options.cell_m, normals up.
RawMesh GroundMesh(const Terrain& terrain, const GroundOptions& options);

struct OpenGroundPoleOptions {
  PoleOptions pole;
  double candidate_spacing_m = 25.0;  // candidates on a square grid through the centre
  double clearance_m = 2.0;           // no building within this radius of the pole (8 rays)
  double street_probe_m = 30.0;       // the pole looks along its most open direction (8 probed)
};

// Poles on open ground: candidates on a grid through the centre of the buildings' bounding
// box, nearest first; a candidate is kept when no vertical line through it or through eight
// points at clearance_m around it meets a building. Each pole stands height_m above the
// terrain and looks down along the most open of eight horizontal directions (ties to the
// seeded order). InputError when fewer than `count` candidates are open.
std::vector<PolePose> OpenGroundPoles(const RawMesh& buildings, const Terrain& terrain,
                                      const OpenGroundPoleOptions& options);

// ---------------------------------------------------------------------------------------------
// Scene text.

// The benchmark's wide flash LiDAR (data/sensors/wide120.yaml), by name.
inline constexpr const char* kBenchModelName = "wide120";

// A `sensors:` list in apps/README.md's syntax (position + look_at), one flow map per line.
std::string PolesYaml(const std::vector<PolePose>& poles, const std::string& model);

// A complete scene: `meshes` (written relative to the scene file's folder), the wide120 model,
// application {required_resolution 1, acceptable_view_angle_deg 70} and the poles. `comment`
// lines are written first, each prefixed with "# ".
std::string BenchSceneYaml(const std::filesystem::path& scene_file,
                           const std::vector<std::filesystem::path>& meshes,
                           const std::vector<PolePose>& poles,
                           const std::vector<std::string>& comment);

}  // namespace flashcov
