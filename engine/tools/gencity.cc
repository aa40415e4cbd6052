#include "engine/tools/gencity.h"

#include <algorithm>
#include <array>
#include <cctype>
#include <cmath>
#include <limits>
#include <numeric>
#include <utility>

#include "engine/base/json.h"
#include "occlusion/occlusion.h"
#include "sensors/error.h"

namespace flashcov {

namespace fs = std::filesystem;

namespace {

// Generated coordinates are rounded to 1 mm (steps per metre), so the output does not depend
// on the last bit of a platform's floating-point arithmetic.
constexpr double kCoordinateSteps = 1000;
// Pole positions and look_at points are written to 1 cm: short, readable YAML.
constexpr double kPoseSteps = 100;
// Vertical probes start this far above the highest building and end as far below the lowest.
constexpr double kProbeMargin = 1.0;
// Height of the horizontal probes that pick a pole's viewing direction, above the ground.
constexpr double kStreetProbeHeight = 1.5;
constexpr int kProbeDirections = 8;

// v rounded to a multiple of 1 / steps (the integer divided last, so 0.01 steps print short).
double Quantize(double v, double steps) {
  return std::round(v * steps) / steps;
}

// A per-stream seed: the user's seed mixed with a stream index through splitmix64.
std::uint64_t StreamSeed(std::uint64_t seed, std::uint64_t stream) {
  SplitMix64 mix(seed ^ (stream * 0xD1B54A32D192ED03ull));
  return mix.Next();
}

// Stream indices of the independent random choices.
constexpr std::uint64_t kStreamPoleOrder = 1ull << 62;
constexpr std::uint64_t kStreamPoleDirection = (1ull << 62) + 1;

std::uint32_t Index(std::size_t v) {
  FLASHCOV_CHECK_LE(v, static_cast<std::size_t>(std::numeric_limits<std::int32_t>::max()));
  return static_cast<std::uint32_t>(v);
}

// An axis-aligned box building on the ground z = 0: 4 walls and a roof, 10 triangles, every
// triangle wound counter-clockwise seen from outside (right-hand rule normals point out).
void AddBox(RawMesh& m, double x0, double y0, double x1, double y1, double height) {
  const std::uint32_t b = Index(m.VertexCount());
  const double corners[4][2] = {{x0, y0}, {x1, y0}, {x1, y1}, {x0, y1}};  // CCW from above
  for (double z : {0.0, height})
    for (const auto& c : corners) m.positions.insert(m.positions.end(), {c[0], c[1], z});
  // Vertices b + k: base corner k; b + 4 + k: roof corner k.
  for (std::uint32_t k = 0; k < 4; ++k) {
    const std::uint32_t k1 = (k + 1) % 4;
    m.triangles.insert(m.triangles.end(), {b + k, b + k1, b + 4 + k1});
    m.triangles.insert(m.triangles.end(), {b + k, b + 4 + k1, b + 4 + k});
  }
  m.triangles.insert(m.triangles.end(), {b + 4, b + 5, b + 6, b + 4, b + 6, b + 7});
}

// A grid of cells_x × cells_y cells over [x0, x1] × [y0, y1], 2 triangles per cell, normals +z,
// heights from `z(x, y)`.
template <class HeightFn>
void AddGroundGrid(RawMesh& m, double x0, double y0, double x1, double y1, std::size_t cells_x,
                   std::size_t cells_y, const HeightFn& z) {
  const std::uint32_t base = Index(m.VertexCount());
  FLASHCOV_CHECK_LE(m.VertexCount() + (cells_x + 1) * (cells_y + 1),
                    static_cast<std::size_t>(std::numeric_limits<std::int32_t>::max()));
  m.positions.reserve(m.positions.size() + 3 * (cells_x + 1) * (cells_y + 1));
  m.triangles.reserve(m.triangles.size() + 6 * cells_x * cells_y);
  for (std::size_t j = 0; j <= cells_y; ++j) {
    const double y = Quantize(
        y0 + (y1 - y0) * static_cast<double>(j) / static_cast<double>(cells_y), kCoordinateSteps);
    for (std::size_t i = 0; i <= cells_x; ++i) {
      const double x = Quantize(
          x0 + (x1 - x0) * static_cast<double>(i) / static_cast<double>(cells_x), kCoordinateSteps);
      m.positions.insert(m.positions.end(), {x, y, z(x, y)});
    }
  }
  const auto row = static_cast<std::uint32_t>(cells_x + 1);
  for (std::size_t j = 0; j < cells_y; ++j)
    for (std::size_t i = 0; i < cells_x; ++i) {
      const std::uint32_t v00 =
          base + static_cast<std::uint32_t>(j) * row + static_cast<std::uint32_t>(i);
      const std::uint32_t v10 = v00 + 1, v01 = v00 + row, v11 = v01 + 1;
      m.triangles.insert(m.triangles.end(), {v00, v10, v11, v00, v11, v01});
    }
}

// Triangles per block at the nominal density: expected buildings plus the ground of one
// block period at kGroundCell.
double NominalTrianglesPerBlock() {
  const double lots = kLotsPerSide * kLotsPerSide;
  const double buildings = lots * (1.0 - 1.0 / kEmptyLotOneIn);
  const double ground_cells = (kBlockPeriod / kGroundCell) * (kBlockPeriod / kGroundCell);
  return buildings * kBoxTriangles + 2 * ground_cells;
}

std::string YamlScalar(const std::string& s) {
  const bool plain = !s.empty() && std::all_of(s.begin(), s.end(), [](unsigned char c) {
    return std::isalnum(c) || c == '.' || c == '_' || c == '/' || c == '-';
  });
  if (plain && s[0] != '-') return s;
  std::string q = "\"";
  for (char c : s) {
    if (c == '"' || c == '\\') q += '\\';
    q += c;
  }
  return q + "\"";
}

std::string Triple(const Vec3& v) {
  return "[" + FormatNumber(v.x()) + ", " + FormatNumber(v.y()) + ", " + FormatNumber(v.z()) + "]";
}

}  // namespace

// ---------------------------------------------------------------------------------------------
// The city.

CityLayout PlanCity(const CityOptions& options) {
  FLASHCOV_CHECK_LE(kMinCityTriangles, options.triangles);
  FLASHCOV_CHECK_LE(options.triangles, kMaxCityTriangles);
  CityLayout layout;
  const double blocks = static_cast<double>(options.triangles) / NominalTrianglesPerBlock();
  layout.blocks_per_side = std::max(1, static_cast<int>(std::lround(std::sqrt(blocks))));
  layout.half_extent = 0.5 * (layout.blocks_per_side * kBlockPeriod + kStreetWidth);
  return layout;
}

GeneratedCity GenerateCity(const CityOptions& options) {
  GeneratedCity city;
  city.layout = PlanCity(options);
  const CityLayout& L = city.layout;
  const int G = L.blocks_per_side;
  RawMesh& m = city.mesh;

  // Buildings, block by block, each block from its own stream.
  const std::size_t max_buildings =
      static_cast<std::size_t>(G) * static_cast<std::size_t>(G) * kLotsPerSide * kLotsPerSide;
  m.positions.reserve(3 * 8 * max_buildings);
  m.triangles.reserve(3 * kBoxTriangles * max_buildings);
  constexpr double kLot = kBlockSide / kLotsPerSide;
  for (int bj = 0; bj < G; ++bj)
    for (int bi = 0; bi < G; ++bi) {
      SplitMix64 rng(StreamSeed(options.seed, static_cast<std::uint64_t>(bj) * G + bi));
      const double bx = L.Intersection(bi) + 0.5 * kStreetWidth;
      const double by = L.Intersection(bj) + 0.5 * kStreetWidth;
      for (int lj = 0; lj < kLotsPerSide; ++lj)
        for (int li = 0; li < kLotsPerSide; ++li) {
          const bool empty = rng.Below(kEmptyLotOneIn) == 0;
          const double w = rng.Uniform(kFootprintMin, kFootprintMax);
          const double d = rng.Uniform(kFootprintMin, kFootprintMax);
          const double ux = rng.Uniform(), uy = rng.Uniform(), uh = rng.Uniform();
          if (empty) continue;
          const double x0 = bx + li * kLot + kLotMargin + ux * (kLot - 2 * kLotMargin - w);
          const double y0 = by + lj * kLot + kLotMargin + uy * (kLot - 2 * kLotMargin - d);
          const double h = kHeightMin + (kHeightMax - kHeightMin) * uh * uh;
          AddBox(m, Quantize(x0, kCoordinateSteps), Quantize(y0, kCoordinateSteps),
                 Quantize(x0 + w, kCoordinateSteps), Quantize(y0 + d, kCoordinateSteps),
                 Quantize(h, kCoordinateSteps));
          ++city.buildings;
        }
    }

  // The ground takes the rest of the budget: about square cells, 2 triangles each.
  const auto target = static_cast<double>(options.triangles);
  const double ground = std::max(2.0, target - static_cast<double>(city.BuildingTriangles()));
  const auto cx = std::max<long long>(1, std::llround(std::sqrt(ground / 2)));
  const auto cy = std::max<long long>(1, std::llround(ground / (2.0 * static_cast<double>(cx))));
  city.ground_cells_x = static_cast<std::size_t>(cx);
  city.ground_cells_y = static_cast<std::size_t>(cy);
  const double h = L.half_extent;
  AddGroundGrid(m, -h, -h, h, h, city.ground_cells_x, city.ground_cells_y,
                [](double, double) { return 0.0; });
  return city;
}

std::vector<PolePose> CityPoles(const CityLayout& layout, const PoleOptions& options) {
  const int n = layout.blocks_per_side + 1;
  const std::size_t intersections = static_cast<std::size_t>(n) * static_cast<std::size_t>(n);
  if (options.count < 0 || static_cast<std::size_t>(options.count) > intersections)
    throw InputError("", "--sensor-count",
                     "the city has " + std::to_string(intersections) + " street intersections, " +
                         std::to_string(options.count) + " poles requested");
  struct Candidate {
    double distance2;
    std::uint64_t key;
    int i, j;
  };
  std::vector<Candidate> c;
  c.reserve(intersections);
  SplitMix64 order(StreamSeed(options.seed, kStreamPoleOrder));
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) {
      const double x = layout.Intersection(i), y = layout.Intersection(j);
      c.push_back({x * x + y * y, order.Next(), i, j});
    }
  std::sort(c.begin(), c.end(), [](const Candidate& a, const Candidate& b) {
    return a.distance2 < b.distance2 || (a.distance2 == b.distance2 && a.key < b.key);
  });
  static constexpr double kStreetDirections[4][2] = {{1, 0}, {0, 1}, {-1, 0}, {0, -1}};
  SplitMix64 dir(StreamSeed(options.seed, kStreamPoleDirection));
  std::vector<PolePose> poles;
  for (int k = 0; k < options.count; ++k) {
    const double x = layout.Intersection(c[static_cast<std::size_t>(k)].i);
    const double y = layout.Intersection(c[static_cast<std::size_t>(k)].j);
    const auto& d = kStreetDirections[dir.Below(4)];
    PolePose p;
    p.position = Vec3(x, y, options.height_m);
    p.look_at = Vec3(x + options.look_distance_m * d[0], y + options.look_distance_m * d[1], 0.0);
    poles.push_back(p);
  }
  return poles;
}

// ---------------------------------------------------------------------------------------------
// Ground under a building mesh.

Terrain::Terrain(const RawMesh& buildings, const GroundOptions& options) {
  FLASHCOV_CHECK(options.cell_m > 0 && options.height_cell_m > 0 && options.margin_m >= 0);
  if (buildings.VertexCount() == 0) throw InputError("", "", "the building mesh has no vertices");
  const double inf = std::numeric_limits<double>::infinity();
  buildings_ = {inf, inf, -inf, -inf};
  min_z_ = inf, max_z_ = -inf;
  for (std::size_t v = 0; v < buildings.VertexCount(); ++v) {
    const double* p = &buildings.positions[3 * v];
    if (!(std::isfinite(p[0]) && std::isfinite(p[1]) && std::isfinite(p[2]))) continue;
    buildings_.min_x = std::min(buildings_.min_x, p[0]);
    buildings_.max_x = std::max(buildings_.max_x, p[0]);
    buildings_.min_y = std::min(buildings_.min_y, p[1]);
    buildings_.max_y = std::max(buildings_.max_y, p[1]);
    min_z_ = std::min(min_z_, p[2]);
    max_z_ = std::max(max_z_, p[2]);
  }
  if (!(buildings_.min_x <= buildings_.max_x))
    throw InputError("", "", "the building mesh has no finite vertex");
  extent_ = {buildings_.min_x - options.margin_m, buildings_.min_y - options.margin_m,
             buildings_.max_x + options.margin_m, buildings_.max_y + options.margin_m};
  cell_ = options.height_cell_m;
  nx_ = std::max<std::size_t>(
      1, static_cast<std::size_t>(std::ceil((extent_.max_x - extent_.min_x) / cell_)));
  ny_ = std::max<std::size_t>(
      1, static_cast<std::size_t>(std::ceil((extent_.max_y - extent_.min_y) / cell_)));
  const auto cell_of = [&](double v, double lo, std::size_t n) {
    const double c = std::floor((v - lo) / cell_);
    return static_cast<std::size_t>(std::clamp(c, 0.0, static_cast<double>(n - 1)));
  };

  // 1. The lowest vertex of each cell.
  std::vector<double> h(nx_ * ny_, inf);
  for (std::size_t v = 0; v < buildings.VertexCount(); ++v) {
    const double* p = &buildings.positions[3 * v];
    if (!(std::isfinite(p[0]) && std::isfinite(p[1]) && std::isfinite(p[2]))) continue;
    double& cell = h[cell_of(p[1], extent_.min_y, ny_) * nx_ + cell_of(p[0], extent_.min_x, nx_)];
    cell = std::min(cell, p[2]);
  }
  // 2. Empty cells from their known 8-neighbours, one ring per pass (a pass reads only the
  //    previous pass's cells, so the result does not depend on the scan order).
  std::vector<double> next = h;
  for (bool missing = true; missing;) {
    missing = false;
    bool progressed = false;
    for (std::size_t j = 0; j < ny_; ++j)
      for (std::size_t i = 0; i < nx_; ++i) {
        if (std::isfinite(h[j * nx_ + i])) continue;
        double sum = 0;
        int count = 0;
        for (std::size_t nj = j ? j - 1 : 0; nj <= std::min(j + 1, ny_ - 1); ++nj)
          for (std::size_t ni = i ? i - 1 : 0; ni <= std::min(i + 1, nx_ - 1); ++ni)
            if (std::isfinite(h[nj * nx_ + ni])) sum += h[nj * nx_ + ni], ++count;
        if (count) {
          next[j * nx_ + i] = sum / count;
          progressed = true;
        } else {
          missing = true;
        }
      }
    h = next;
    FLASHCOV_CHECK(progressed || !missing);
  }
  // 3. The 3 × 3 minimum: every bilinear value is then at most the lowest vertex of the
  //    cell it lies in.
  height_.resize(h.size());
  for (std::size_t j = 0; j < ny_; ++j)
    for (std::size_t i = 0; i < nx_; ++i) {
      double lo = inf;
      for (std::size_t nj = j ? j - 1 : 0; nj <= std::min(j + 1, ny_ - 1); ++nj)
        for (std::size_t ni = i ? i - 1 : 0; ni <= std::min(i + 1, nx_ - 1); ++ni)
          lo = std::min(lo, h[nj * nx_ + ni]);
      height_[j * nx_ + i] = lo;
    }
}

double Terrain::HeightAt(double x, double y) const {
  // Continuous cell coordinates with cell centres at integers.
  const double u = std::clamp((x - extent_.min_x) / cell_ - 0.5, 0.0, static_cast<double>(nx_ - 1));
  const double v = std::clamp((y - extent_.min_y) / cell_ - 0.5, 0.0, static_cast<double>(ny_ - 1));
  const auto i0 = static_cast<std::size_t>(u), j0 = static_cast<std::size_t>(v);
  const std::size_t i1 = std::min(i0 + 1, nx_ - 1), j1 = std::min(j0 + 1, ny_ - 1);
  const double fu = u - static_cast<double>(i0), fv = v - static_cast<double>(j0);
  const double h0 = height_[j0 * nx_ + i0] * (1 - fu) + height_[j0 * nx_ + i1] * fu;
  const double h1 = height_[j1 * nx_ + i0] * (1 - fu) + height_[j1 * nx_ + i1] * fu;
  return h0 * (1 - fv) + h1 * fv;
}

RawMesh GroundMesh(const Terrain& terrain, const GroundOptions& options) {
  FLASHCOV_CHECK(options.cell_m > 0);
  const Rect& e = terrain.extent();
  const auto cells = [&](double length) {
    return std::max<std::size_t>(1, static_cast<std::size_t>(std::ceil(length / options.cell_m)));
  };
  RawMesh m;
  AddGroundGrid(m, e.min_x, e.min_y, e.max_x, e.max_y, cells(e.max_x - e.min_x),
                cells(e.max_y - e.min_y), [&](double x, double y) {
                  // Rounded down, so the rounding never lifts the ground above a base.
                  return std::floor(terrain.HeightAt(x, y) * kCoordinateSteps) / kCoordinateSteps;
                });
  return m;
}

std::vector<PolePose> OpenGroundPoles(const RawMesh& buildings, const Terrain& terrain,
                                      const OpenGroundPoleOptions& options) {
  const PoleOptions& po = options.pole;
  FLASHCOV_CHECK(options.candidate_spacing_m > 0);
  const Rect& box = terrain.buildings();
  // Float vertices re-centred on the bounding box (float32 precision), one float of padding.
  const Vec3 centre(box.CentreX(), box.CentreY(),
                    0.5 * (terrain.buildings_min_z() + terrain.buildings_max_z()));
  std::vector<float> vertices(3 * buildings.VertexCount() + 1, 0.0f);
  for (std::size_t v = 0; v < buildings.VertexCount(); ++v)
    for (int k = 0; k < 3; ++k)
      vertices[3 * v + k] = static_cast<float>(buildings.positions[3 * v + k] - centre[k]);
  const RayScene rays(vertices.data(), buildings.VertexCount(), buildings.triangles.data(),
                      buildings.TriangleCount());

  // Candidates on a grid through the centre, inside the bounding box, nearest first.
  struct Candidate {
    long long distance2;
    std::uint64_t key;
    double x, y;
  };
  const double s = options.candidate_spacing_m;
  const auto lo_i = static_cast<long long>(std::ceil((box.min_x - centre.x()) / s));
  const auto hi_i = static_cast<long long>(std::floor((box.max_x - centre.x()) / s));
  const auto lo_j = static_cast<long long>(std::ceil((box.min_y - centre.y()) / s));
  const auto hi_j = static_cast<long long>(std::floor((box.max_y - centre.y()) / s));
  std::vector<Candidate> candidates;
  SplitMix64 order(StreamSeed(po.seed, kStreamPoleOrder));
  for (long long j = lo_j; j <= hi_j; ++j)
    for (long long i = lo_i; i <= hi_i; ++i)
      candidates.push_back({i * i + j * j, order.Next(), centre.x() + static_cast<double>(i) * s,
                            centre.y() + static_cast<double>(j) * s});
  std::sort(candidates.begin(), candidates.end(), [](const Candidate& a, const Candidate& b) {
    return a.distance2 < b.distance2 || (a.distance2 == b.distance2 && a.key < b.key);
  });

  const float top = static_cast<float>(terrain.buildings_max_z() - centre.z() + kProbeMargin);
  const float depth =
      static_cast<float>(terrain.buildings_max_z() - terrain.buildings_min_z() + 2 * kProbeMargin);
  SplitMix64 dir_rng(StreamSeed(po.seed, kStreamPoleDirection));
  std::vector<PolePose> poles;
  for (const Candidate& c : candidates) {
    if (static_cast<int>(poles.size()) >= po.count) break;
    // Vertical probes through the candidate and 8 points around it.
    std::array<Segment, 1 + kProbeDirections> probes;
    for (int k = 0; k <= kProbeDirections; ++k) {
      const double a = 2 * kPi * (k - 1) / kProbeDirections;
      const double r = k == 0 ? 0.0 : options.clearance_m;
      probes[static_cast<std::size_t>(k)] = {
          {static_cast<float>(c.x + r * std::cos(a) - centre.x()),
           static_cast<float>(c.y + r * std::sin(a) - centre.y()), top},
          {0.0f, 0.0f, -1.0f},
          depth};
    }
    std::array<std::uint8_t, 1 + kProbeDirections> hit{};
    rays.Occluded(probes.data(), probes.size(), hit.data());
    if (std::any_of(hit.begin(), hit.end(), [](std::uint8_t h) { return h != 0; })) continue;

    // The most open of 8 horizontal directions, at kStreetProbeHeight above the ground.
    const double ground = terrain.HeightAt(c.x, c.y);
    std::array<Ray, kProbeDirections> street;
    for (int k = 0; k < kProbeDirections; ++k) {
      const double a = 2 * kPi * k / kProbeDirections;
      street[static_cast<std::size_t>(k)] = {
          {static_cast<float>(c.x - centre.x()), static_cast<float>(c.y - centre.y()),
           static_cast<float>(ground + kStreetProbeHeight - centre.z())},
          {static_cast<float>(std::cos(a)), static_cast<float>(std::sin(a)), 0.0f},
          static_cast<float>(options.street_probe_m)};
    }
    std::array<Hit, kProbeDirections> hits;
    rays.Intersect(street.data(), street.size(), hits.data());
    const auto start = static_cast<int>(dir_rng.Below(kProbeDirections));
    int best = start;
    double best_free = -1;
    for (int n = 0; n < kProbeDirections; ++n) {
      const int k = (start + n) % kProbeDirections;
      const Hit& h = hits[static_cast<std::size_t>(k)];
      const double free = h.prim == kNoHit ? options.street_probe_m : h.t;
      if (free > best_free) best_free = free, best = k;
    }
    const double a = 2 * kPi * best / kProbeDirections;
    const double lx = Quantize(c.x + po.look_distance_m * std::cos(a), kPoseSteps);
    const double ly = Quantize(c.y + po.look_distance_m * std::sin(a), kPoseSteps);
    PolePose p;
    p.position = Vec3(Quantize(c.x, kPoseSteps), Quantize(c.y, kPoseSteps),
                      Quantize(ground + po.height_m, kPoseSteps));
    p.look_at = Vec3(lx, ly, Quantize(terrain.HeightAt(lx, ly), kPoseSteps));
    poles.push_back(p);
  }
  if (static_cast<int>(poles.size()) < po.count)
    throw InputError("", "--sensor-count",
                     "only " + std::to_string(poles.size()) + " open-ground pole sites found, " +
                         std::to_string(po.count) + " requested");
  return poles;
}

// ---------------------------------------------------------------------------------------------
// Scene text.

std::string PolesYaml(const std::vector<PolePose>& poles, const std::string& model) {
  std::string s = "sensors:\n";
  for (const PolePose& p : poles)
    s += "  - {model: " + model + ", position: " + Triple(p.position) +
         ", look_at: " + Triple(p.look_at) + "}\n";
  return s;
}

std::string BenchSceneYaml(const fs::path& scene_file, const std::vector<fs::path>& meshes,
                           const std::vector<PolePose>& poles,
                           const std::vector<std::string>& comment) {
  FLASHCOV_CHECK(!meshes.empty());
  const fs::path dir = fs::absolute(scene_file).lexically_normal().parent_path();
  std::vector<std::string> entries;
  for (const fs::path& m : meshes) {
    const fs::path abs = fs::absolute(m).lexically_normal();
    const fs::path rel = abs.lexically_relative(dir);
    entries.push_back(YamlScalar((rel.empty() ? abs : rel).generic_string()));
  }
  std::string s;
  for (const std::string& line : comment) s += "# " + line + "\n";
  s += "scene:\n  mesh: ";
  if (entries.size() == 1) {
    s += entries[0];
  } else {
    s += "[";
    for (std::size_t i = 0; i < entries.size(); ++i) s += (i ? ", " : "") + entries[i];
    s += "]";
  }
  s += "\n  origin: auto\n";
  s += std::string("models:\n  ") + kBenchModelName + ":\n" +
       "    receiver_fov_deg: [120, 30]\n"
       "    emitter_divergence_deg: [124, 34]\n"
       "    pixels: [128, 32]\n"
       "    pulse_width_ns: 5\n"
       "    nominal_range: 60\n"
       "application:\n"
       "  required_resolution: 1.0\n"
       "  acceptable_view_angle_deg: 70\n";
  return s + PolesYaml(poles, kBenchModelName);
}

}  // namespace flashcov
