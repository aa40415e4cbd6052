// flashcov gencity: procedural benchmark scenes (issue #6).
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <string>

#include "apps/cli.h"
#include "apps/commands.h"
#include "engine/base/atomic_file.h"
#include "engine/base/json.h"
#include "engine/base/limits.h"
#include "engine/coverage/session.h"
#include "engine/tools/gencity.h"
#include "engine/world/mesh_io.h"
#include "sensors/error.h"

namespace flashcov::cli {

namespace {

namespace fs = std::filesystem;

constexpr const char* kHelp =
    "usage: flashcov gencity --triangles N --seed S --out FILE.ply [--sensors FILE.yaml]\n"
    "                        [--sensor-count K] [--scene FILE.yaml] [--quiet]\n"
    "       flashcov gencity --ground-for MESH --out GROUND.ply [--ground-cell M] [--seed S]\n"
    "                        [--sensors FILE.yaml] [--sensor-count K] [--scene FILE.yaml]\n"
    "\n"
    "A procedural box city of about N triangles (within about 1 % for N >= 10000; N in\n"
    "[1000, 500000000]), deterministic for a seed (the same PLY, byte for byte, everywhere),\n"
    "written as a binary little-endian PLY (double vertices). Z up, metres, centred on (0, 0):\n"
    "  blocks      G x G blocks of 64 m x 64 m, G = round(sqrt(N / 940)) (at least 1)\n"
    "  streets     16 m wide between blocks and around the city (centrelines every 80 m):\n"
    "              strips of the ground grid; the city is (80 G + 16) m square, e.g.\n"
    "              1 M triangles: G = 33, 2656 m; 10 M: G = 103, 8256 m\n"
    "  buildings   4 x 4 lots of 16 m per block, 1 lot in 8 (on average) empty; one box per lot,\n"
    "              footprint sides uniform in [8, 14] m (at least 1 m from the lot's edges),\n"
    "              height 6 + 34 u^2 m (6 to 40 m, median about 14.5 m); 4 walls + roof,\n"
    "              10 triangles, normals out, on the ground (z = 0), open at the bottom\n"
    "  ground      a triangulated grid at z = 0 over the whole city, cells of about 4 m, the\n"
    "              cell count chosen so that buildings + ground is close to N\n"
    "--sensors FILE.yaml writes a `sensors:` list of K (--sensor-count, default 7) poles at\n"
    "the street intersections nearest the centre: model wide120, 8 m high, each looking at\n"
    "the ground 6 m down one of its streets (chosen by the seed).\n"
    "--scene FILE.yaml writes a complete scene: the mesh (relative to the scene's folder),\n"
    "the wide120 model (receiver 120 x 30 deg, beam 124 x 34 deg, 128 x 32 pixels, 5 ns,\n"
    "nominal range 60 m), application {required_resolution 1, acceptable_view_angle_deg 70}\n"
    "and the poles.\n"
    "\n"
    "--ground-for MESH: instead of a city, a ground for a building mesh without terrain (z\n"
    "up, metres; e.g. Linz LoD2): a grid of --ground-cell M metres (default 5) over the\n"
    "buildings' bounding box plus 20 m, its height at every point at most the lowest building\n"
    "vertex of the 10 m cell around it (3 x 3 minimum of the per-cell lowest vertices; empty\n"
    "cells filled from their neighbours, bilinear in between). The poles stand on open ground:\n"
    "a 25 m grid of candidates through the centre of the buildings, nearest first, kept when\n"
    "no vertical line through it or 2 m around it meets a building; 8 m above the ground,\n"
    "looking 6 m along the most open of 8 directions. The scene lists MESH and the ground.";

// Creates the folder of an output file when needed (an unwritable one is bad input).
void PrepareOutput(const fs::path& file) {
  if (file.has_parent_path()) EnsureWritableDir(file.parent_path());
}

// Bytes per triangle of a generated city while it is built and written: positions and
// indices (about 32 B) and the binary PLY built in memory (about 30 B).
constexpr double kCityBytesPerTriangle = 64;

// What a run makes: the mesh, the poles, and for the scene file its meshes and comment.
struct Generated {
  RawMesh mesh;
  std::vector<PolePose> poles;
  std::vector<fs::path> scene_meshes;
  std::vector<std::string> comment;
  std::string summary;
};

// The options' rules, the pole options, and three different output files, none of them the
// mesh read with --ground-for, none a folder; their folders are made.
PoleOptions CheckArguments(const Args& args) {
  if (!args.positional().empty())
    throw UsageError("flashcov gencity: unexpected argument '" + args.positional()[0] + "'");
  if (!args.Has("--out")) throw UsageError("flashcov gencity: --out FILE.ply is required");
  const bool ground_mode = args.Has("--ground-for");
  if (ground_mode == args.Has("--triangles"))
    throw UsageError("flashcov gencity: give either --triangles N or --ground-for MESH");
  if (!ground_mode && !args.Has("--seed"))
    throw UsageError("flashcov gencity: --seed S is required");
  if (!ground_mode && args.Has("--ground-cell"))
    throw UsageError("flashcov gencity: --ground-cell goes with --ground-for");
  if (args.Has("--sensor-count") && !args.Has("--sensors") && !args.Has("--scene"))
    throw UsageError("flashcov gencity: --sensor-count needs --sensors or --scene");

  PoleOptions poles_options;
  if (args.Has("--seed")) {
    const long long seed = args.Integer("--seed");
    if (seed < 0) throw UsageError("flashcov gencity: --seed must be non-negative");
    poles_options.seed = static_cast<std::uint64_t>(seed);
  }
  if (args.Has("--sensor-count")) {
    const long long k = args.Integer("--sensor-count");
    if (k < 1 || k > 65534)
      throw UsageError("flashcov gencity: --sensor-count must be in [1, 65534]");
    poles_options.count = static_cast<int>(k);
  }
  std::vector<std::pair<const char*, fs::path>> outputs;
  for (const char* opt : {"--out", "--sensors", "--scene"})
    if (args.Has(opt)) outputs.emplace_back(opt, fs::absolute(args.Get(opt)).lexically_normal());
  for (std::size_t i = 0; i < outputs.size(); ++i) {
    std::error_code ec;
    if (fs::is_directory(outputs[i].second, ec))
      throw InputError(outputs[i].second.string(), outputs[i].first,
                       "is an existing folder, not a file name");
    if (ground_mode && fs::equivalent(outputs[i].second, args.Get("--ground-for"), ec))
      throw InputError(outputs[i].second.string(), outputs[i].first,
                       "would overwrite the --ground-for mesh");
    for (std::size_t j = 0; j < i; ++j)
      if (outputs[i].second == outputs[j].second)
        throw InputError(outputs[i].second.string(), outputs[i].first,
                         std::string("names the same file as ") + outputs[j].first);
  }
  for (const auto& [opt, file] : outputs) PrepareOutput(file);

  return poles_options;
}

// A procedural city of --triangles N (and its poles, before any work: a bad --sensor-count
// fails first).
Generated MakeCity(const Args& args, const PoleOptions& poles_options, bool want_poles,
                   const fs::path& out, Progress& progress) {
  Generated g;
  RawMesh& mesh = g.mesh;
  std::vector<PolePose>& poles = g.poles;
  const long long n = args.Integer("--triangles");
  if (n < static_cast<long long>(kMinCityTriangles) ||
      n > static_cast<long long>(kMaxCityTriangles))
    throw UsageError("flashcov gencity: --triangles must be in [" +
                     std::to_string(kMinCityTriangles) + ", " + std::to_string(kMaxCityTriangles) +
                     "]");
  // The mesh in memory (positions, indices) and its PLY bytes, built whole before writing.
  RequireMemory("", "--triangles", "a city of " + std::to_string(n) + " triangles",
                static_cast<double>(n) * kCityBytesPerTriangle);
  CityOptions co;
  co.triangles = static_cast<std::uint64_t>(n);
  co.seed = poles_options.seed;
  // The poles first: a bad --sensor-count must fail before any work.
  if (want_poles) poles = CityPoles(PlanCity(co), poles_options);
  progress.Update(0.1, "generating");
  GeneratedCity city = GenerateCity(co);
  mesh = std::move(city.mesh);
  const double side = 2 * city.layout.half_extent;
  char buf[256];
  std::snprintf(buf, sizeof buf,
                "%zu triangles (target %lld, %+.2f %%): %zu buildings (%zu triangles), ground "
                "%zu x %zu cells (%zu triangles), %d x %d blocks, %.0f m x %.0f m",
                mesh.TriangleCount(), n,
                100.0 * (static_cast<double>(mesh.TriangleCount()) / static_cast<double>(n) - 1),
                city.buildings, city.BuildingTriangles(), city.ground_cells_x, city.ground_cells_y,
                2 * city.ground_cells_x * city.ground_cells_y, city.layout.blocks_per_side,
                city.layout.blocks_per_side, side, side);
  g.summary = buf;
  g.scene_meshes.push_back(out);
  g.comment.push_back("A benchmark city: flashcov gencity --triangles " + std::to_string(n) +
                      " --seed " + std::to_string(poles_options.seed) + " --sensor-count " +
                      std::to_string(poles_options.count));
  return g;
}

// A ground for the building mesh of --ground-for (and poles on its open ground).
Generated MakeGround(const Args& args, const PoleOptions& poles_options, bool want_poles,
                     const fs::path& out, Progress& progress) {
  Generated g;
  RawMesh& mesh = g.mesh;
  std::vector<PolePose>& poles = g.poles;
  GroundOptions go;
  if (args.Has("--ground-cell")) {
    go.cell_m = args.Number("--ground-cell");
    if (!(go.cell_m >= 0.1))
      throw UsageError("flashcov gencity: --ground-cell must be at least 0.1 m");
  }
  const fs::path buildings_file = args.Get("--ground-for");
  progress.Update(0.05, "reading");
  const RawMesh buildings = ReadMeshFile(buildings_file);
  progress.Update(0.3, "terrain");
  {
    // The base-height map has a cell per height_cell_m over the mesh's box plus the margin.
    double lo[2] = {kInf, kInf}, hi[2] = {-kInf, -kInf};
    for (std::size_t v = 0; v < buildings.VertexCount(); ++v)
      for (int k = 0; k < 2; ++k)
        lo[k] = std::min(lo[k], buildings.positions[3 * v + k]),
        hi[k] = std::max(hi[k], buildings.positions[3 * v + k]);
    const double pad = 2 * go.margin_m;
    const double cells = (hi[0] - lo[0] + pad) / std::min(go.cell_m, go.height_cell_m) *
                         ((hi[1] - lo[1] + pad) / std::min(go.cell_m, go.height_cell_m));
    RequireMemory(buildings_file.string(), "--ground-cell",
                  "a ground grid of " + FormatNumber(cells) + " cells", cells * 64);
  }
  Terrain terrain(buildings, go);
  const std::size_t cells_x = static_cast<std::size_t>(
      std::ceil((terrain.extent().max_x - terrain.extent().min_x) / go.cell_m));
  const std::size_t cells_y = static_cast<std::size_t>(
      std::ceil((terrain.extent().max_y - terrain.extent().min_y) / go.cell_m));
  if (2.0 * static_cast<double>(cells_x) * static_cast<double>(cells_y) >
      static_cast<double>(kMaxCityTriangles))
    throw UsageError("flashcov gencity: --ground-cell is too small for this mesh");
  mesh = GroundMesh(terrain, go);
  if (want_poles) {
    progress.Update(0.6, "poles");
    OpenGroundPoleOptions po;
    po.pole = poles_options;
    try {
      poles = OpenGroundPoles(buildings, terrain, po);
    } catch (const InputError& e) {
      throw InputError(buildings_file.string(), e.key(), e.reason());
    }
  }
  double z_lo = mesh.positions[2], z_hi = mesh.positions[2];
  for (std::size_t v = 0; v < mesh.VertexCount(); ++v)
    z_lo = std::min(z_lo, mesh.positions[3 * v + 2]),
    z_hi = std::max(z_hi, mesh.positions[3 * v + 2]);
  char buf[256];
  std::snprintf(buf, sizeof buf,
                "ground of %zu triangles (%zu x %zu cells) for %zu building triangles, "
                "%.0f m x %.0f m, heights %.2f to %.2f m",
                mesh.TriangleCount(), cells_x, cells_y, buildings.TriangleCount(),
                terrain.extent().max_x - terrain.extent().min_x,
                terrain.extent().max_y - terrain.extent().min_y, z_lo, z_hi);
  g.summary = buf;
  g.scene_meshes = {buildings_file, out};
  g.comment.push_back("A benchmark scene: flashcov gencity --ground-for " +
                      buildings_file.filename().string() + " --seed " +
                      std::to_string(poles_options.seed) + " --sensor-count " +
                      std::to_string(poles_options.count));
  return g;
}

}  // namespace

int GenCity(int argc, char** argv) {
  Args args("gencity", argc, argv,
            {"--triangles", "--seed", "--out", "--sensors", "--sensor-count", "--scene",
             "--ground-for", "--ground-cell"},
            {});
  if (args.help()) {
    std::puts(kHelp);
    return 0;
  }
  const PoleOptions poles_options = CheckArguments(args);
  const bool want_poles = args.Has("--sensors") || args.Has("--scene");
  const fs::path out = args.Get("--out");
  Progress progress("gencity", args.quiet());
  const auto t0 = std::chrono::steady_clock::now();
  Generated g = args.Has("--ground-for")
                    ? MakeGround(args, poles_options, want_poles, out, progress)
                    : MakeCity(args, poles_options, want_poles, out, progress);
  const double generate_s = SecondsSince(t0);
  progress.Update(0.7, "writing");
  const auto t1 = std::chrono::steady_clock::now();
  WritePlyBinary(out, g.mesh);
  if (args.Has("--sensors"))
    WriteFileAtomic(args.Get("--sensors"), PolesYaml(g.poles, kBenchModelName));
  if (args.Has("--scene")) {
    g.comment.push_back("Regenerate with data/bench/make.sh; bench with flashcov bench THIS_FILE.");
    WriteFileAtomic(args.Get("--scene"),
                    BenchSceneYaml(args.Get("--scene"), g.scene_meshes, g.poles, g.comment));
  }
  const double write_s = SecondsSince(t1);
  progress.Done();
  const std::string pole_note = want_poles ? ", " + std::to_string(g.poles.size()) + " poles" : "";
  std::printf("gencity: %s\n  %s written in %.3f s (generated in %.3f s)%s\n", g.summary.c_str(),
              out.string().c_str(), write_s, generate_s, pole_note.c_str());
  return 0;
}

}  // namespace flashcov::cli
