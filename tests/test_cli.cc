// The command line end to end (apps/README.md): outputs, their meaning, determinism, bad input.
#include <gtest/gtest.h>

#include <regex>

#include "test_util.h"

namespace flashcov {
namespace {
namespace fs = std::filesystem;

using test::RunCli;

// A small scene with occlusion and several sensors: ground, a wall and a box building.
struct CliScene {
  fs::path dir;
  fs::path scene;
  CliScene() {
    dir = test::TempDir("cliscene");
    test::WriteText(dir / "city.obj", test::ObjText(test::WallAndBoxCity()));
    scene = dir / "scene.yaml";
    test::WriteText(scene,
                    "scene:\n  mesh: city.obj\n" + test::kWideModelAndApplication + R"(sensors:
  - {model: wide, position: [5, 5, 6], rotation_deg: [180, 0, 0]}
  - {model: wide, position: [14, 8, 7], look_at: [14, 14, 0]}
  - {model: wide, position: [4, 16, 5], rotation_deg: [200, 10, 30]}
output:
  heatmap: {resolution: 0.1}
)");
  }
  ~CliScene() { fs::remove_all(dir); }
};

std::vector<std::vector<std::string>> ReadCsv(const std::string& text) {
  std::vector<std::vector<std::string>> rows;
  std::istringstream in(text);
  std::string line;
  while (std::getline(in, line)) {
    std::vector<std::string> cells;
    std::string cell;
    std::istringstream ls(line);
    while (std::getline(ls, cell, ',')) cells.push_back(cell);
    if (!line.empty() && line.back() == ',') cells.push_back("");
    rows.push_back(cells);
  }
  return rows;
}

double JsonNumber(const std::string& json, const std::string& key) {
  const std::regex re("\"" + key + "\": (-?[0-9.eE+-]+)");
  std::smatch m;
  if (!std::regex_search(json, m, re)) return std::nan("");
  return std::stod(m[1]);
}

TEST(Cli, EvaluateWritesContractFilesWithTheirMeaning) {
  CliScene s;
  const fs::path out = s.dir / "out";
  const auto r = RunCli("evaluate " + s.scene.string() + " --out " + out.string() +
                        " --per-point " + (out / "points.csv").string() + " --gradient --quiet");
  ASSERT_EQ(r.status, 0) << r.err;
  for (const char* f : {"report.json", "run.json", "coverage.ply", "points.csv"})
    EXPECT_TRUE(fs::exists(out / f)) << f;
  const std::string report = test::ReadText(out / "report.json");
  const auto rows = ReadCsv(test::ReadText(out / "points.csv"));
  ASSERT_GT(rows.size(), 100u);
  EXPECT_EQ(rows[0].size(), 16u);
  EXPECT_EQ(rows[0][0], "index");
  EXPECT_EQ(rows[0][14], "reason");
  EXPECT_EQ(rows[0][15], "surface");
  // Sums of the CSV reproduce report.json.
  double H = 0, covered = 0, total = 0;
  std::map<std::string, double> by_reason;
  for (std::size_t i = 1; i < rows.size(); ++i) {
    ASSERT_EQ(rows[i].size(), 16u) << i;
    const double area = std::stod(rows[i][7]), phi = std::stod(rows[i][8]),
                 cov = std::stod(rows[i][9]);
    H += area * phi * cov;
    total += area;
    if (std::stoi(rows[i][11]) > 0) covered += area;
    by_reason[rows[i][14]] += area;
    if (rows[i][10] == "-1") {
      EXPECT_EQ(rows[i][12], "");  // no best sensor: gamma and psi empty
      EXPECT_EQ(cov, 0.0);
    }
    if (std::stoi(rows[i][11]) > 0) {
      EXPECT_EQ(rows[i][14], "covered");
    }
  }
  EXPECT_NEAR(JsonNumber(report, "H"), H, 1e-6 * H);
  EXPECT_NEAR(JsonNumber(report, "covered_area"), covered, 1e-6 * covered);
  EXPECT_NEAR(JsonNumber(report, "total_area"), total, 1e-6 * total);
  EXPECT_NEAR(JsonNumber(report, "occluded"), by_reason["occluded"], 1e-6 * total);
  EXPECT_GT(by_reason["occluded"], 0.0);  // the scene has real occlusion
  EXPECT_GT(by_reason["covered"], 0.0);
  EXPECT_NE(report.find("\"gradient\": ["), std::string::npos);
  // run.json names the run; the PLY header is the apps/README.md's.
  const std::string run = test::ReadText(out / "run.json");
  for (const char* k : {"version", "command", "scene_sha256", "threads", "timings_s", "resolved"})
    EXPECT_NE(run.find(std::string("\"") + k + "\""), std::string::npos) << k;
  const std::string ply = test::ReadText(out / "coverage.ply").substr(0, 800);
  EXPECT_NE(ply.find("format binary_little_endian 1.0"), std::string::npos);
  EXPECT_NE(ply.find("property double x"), std::string::npos);
  EXPECT_NE(ply.find("property float coverage"), std::string::npos);
  // The shared checker agrees (names, not values); images are the imaging issue's.
  const fs::path checker = fs::path(FLASHCOV_SHARED_DIR) / "tools/check_outputs.py";
  if (fs::exists(checker)) {
    fs::remove(out / "points.csv");
    const std::string cmd = "python3 " + checker.string() + " " + out.string() +
                            " --without 'heatmap.png,sensor_*.png,sensors.ply' >/dev/null";
    EXPECT_EQ(std::system(cmd.c_str()), 0);
  }
}

TEST(Cli, ThreadCountDoesNotChangeResults) {
  // Byte-identical report.json, CSV, PLYs and PNGs for --threads 1, 2, 4 and a repeated run.
  CliScene s;
  const char* threads[4] = {"1", "2", "4", "2"};
  const char* files[] = {"report.json", "p.csv",        "coverage.ply", "sensors.ply",
                         "heatmap.png", "sensor_0.png", "sensor_2.png"};
  std::map<std::string, std::string> first;
  for (int i = 0; i < 4; ++i) {
    const fs::path out = s.dir / ("out" + std::to_string(i));
    const auto r =
        RunCli("evaluate " + s.scene.string() + " --out " + out.string() + " --threads " +
               threads[i] + " --gradient --quiet --per-point " + (out / "p.csv").string());
    ASSERT_EQ(r.status, 0) << r.err;
    for (const char* f : files) {
      const std::string bytes = test::ReadText(out / f);
      ASSERT_FALSE(bytes.empty()) << f;
      if (i == 0)
        first[f] = bytes;
      else
        EXPECT_TRUE(bytes == first[f]) << f << " differs with --threads " << threads[i];
    }
  }
}

// Bad input: exit 2, one line on stderr naming the file and the key, no output written.
void ExpectBadInput(const std::string& args, const std::string& must_name,
                    const fs::path& out = {}) {
  const auto r = RunCli(args);
  EXPECT_EQ(r.status, 2) << args << "\n" << r.err;
  EXPECT_EQ(test::CountLines(r.err), 1) << r.err;
  EXPECT_NE(r.err.find(must_name), std::string::npos) << r.err;
  if (!out.empty()) {
    EXPECT_FALSE(fs::exists(out / "report.json")) << args;
  }
}

TEST(Cli, BadInputExitsTwoWithOneLine) {
  CliScene s;
  const std::string good = test::ReadText(s.scene);
  auto variant = [&](const std::string& name, const std::string& from, const std::string& to) {
    std::string t = good;
    t.replace(t.find(from), from.size(), to);
    const fs::path p = s.dir / name;
    test::WriteText(p, t);
    return p.string();
  };
  const fs::path out = s.dir / "bad_out";
  ExpectBadInput("evaluate " + variant("a.yaml", "nominal_range: 15", "nominal_range: 1") +
                     " --out " + out.string(),
                 "models.wide", out);
  ExpectBadInput("evaluate " + variant("b.yaml", "    pixels", "    pixel: 1\n    pixels") +
                     " --out " + out.string(),
                 "models.wide.pixel", out);
  ExpectBadInput(
      "evaluate " + variant("c.yaml", "[90, 60]", "[190, 60]") + " --out " + out.string(),
      "receiver_fov_deg[0]", out);
  ExpectBadInput("evaluate " + variant("d.yaml", "[64, 32]", "[0, 32]") + " --out " + out.string(),
                 "pixels[0]", out);
  ExpectBadInput(
      "evaluate " + variant("e.yaml", "city.obj", "missing.obj") + " --out " + out.string(),
      "scene.mesh", out);
  ExpectBadInput("evaluate " +
                     variant("f.yaml", "    nominal_range: 15",
                             "    nominal_range: 15\n    center: [0, 0, 30]") +
                     " --out " + out.string(),
                 "models.wide.center", out);
  test::WriteText(s.dir / "garbage.obj", "v 1 2\nf 1 2 3\n");
  ExpectBadInput(
      "evaluate " + variant("g.yaml", "city.obj", "garbage.obj") + " --out " + out.string(),
      "garbage.obj", out);
  ExpectBadInput("evaluate " + s.scene.string(), "--out");
  ExpectBadInput("evaluate " + s.scene.string() + " --out " + out.string() + " --bogus", "--bogus");
  // An option where a value belongs is an error, not a file named after the option.
  ExpectBadInput("evaluate " + s.scene.string() + " --out " + out.string() + " --per-point --quiet",
                 "--per-point needs a value");
  EXPECT_FALSE(fs::exists("--quiet"));
  ExpectBadInput("evaluate " + s.scene.string() + " --out /proc/flashcov_cannot_write",
                 "/proc/flashcov_cannot_write");
  ExpectBadInput("validate " + (s.dir / "nope.yaml").string(), "nope.yaml");
}

TEST(Cli, FailedRunLeavesExistingOutputIntact) {
  CliScene s;
  const fs::path out = s.dir / "out";
  ASSERT_EQ(RunCli("evaluate " + s.scene.string() + " --out " + out.string() + " --quiet").status,
            0);
  const std::string before = test::ReadText(out / "report.json");
  std::string t = test::ReadText(s.scene);
  t.replace(t.find("city.obj"), 8, "gone.obj");
  test::WriteText(s.dir / "broken.yaml", t);
  EXPECT_EQ(
      RunCli("evaluate " + (s.dir / "broken.yaml").string() + " --out " + out.string()).status, 2);
  EXPECT_EQ(test::ReadText(out / "report.json"), before);
  for (const auto& e : fs::directory_iterator(out))
    EXPECT_EQ(e.path().string().find(".tmp."), std::string::npos) << "leftover " << e.path();
}

// sensors.csv repeats report.json's sensors[], number for number; report.json carries its
// schema_version and run.json the version `flashcov --version` prints.
TEST(Cli, SensorsCsvRepeatsTheReportsSensors) {
  CliScene s;
  const fs::path out = s.dir / "out";
  const auto r =
      RunCli("evaluate " + s.scene.string() + " --out " + out.string() + " --gradient --quiet");
  ASSERT_EQ(r.status, 0) << r.err;
  const std::string report = test::ReadText(out / "report.json");
  EXPECT_EQ(JsonNumber(report, "schema_version"), 1.0);
  const auto rows = ReadCsv(test::ReadText(out / "sensors.csv"));
  ASSERT_EQ(rows.size(), 4u);  // header and the 3 sensors
  const std::vector<std::string> header = {
      "index",     "model",        "x",         "y",      "z",     "eta_deg", "omega_deg",
      "gamma_deg", "covered_area", "cell_area", "cell_H", "dH_dx", "dH_dy",   "dH_dz",
      "dH_deta",   "dH_domega",    "dH_dgamma"};
  EXPECT_EQ(rows[0], header);
  const std::regex numbers("(?:^|[\\s\\[,:])(-?[0-9][0-9.eE+-]*)");
  for (std::size_t i = 0; i < 3; ++i) {
    const std::vector<std::string>& row = rows[i + 1];
    ASSERT_EQ(row.size(), header.size());
    EXPECT_EQ(row[0], std::to_string(i));
    // The sensor's object in report.json, and its numbers in order: index, position (3),
    // rotation_deg (3), covered_area, cell_area, cell_H, gradient (6).
    const std::size_t at = report.find("\"index\": " + std::to_string(i) + ",");
    ASSERT_NE(at, std::string::npos);
    const std::string obj = report.substr(at, report.find('}', at) - at);
    EXPECT_NE(obj.find("\"model\": \"" + row[1] + "\""), std::string::npos) << obj;
    std::vector<std::string> json_numbers;
    for (auto m = std::sregex_iterator(obj.begin(), obj.end(), numbers);
         m != std::sregex_iterator(); ++m)
      json_numbers.push_back((*m)[1].str());
    ASSERT_EQ(json_numbers.size(), 1u + 15u) << obj;
    for (std::size_t k = 2; k < row.size(); ++k)
      EXPECT_EQ(row[k], json_numbers[k - 1]) << header[k] << " of sensor " << i;
  }
  const auto v = RunCli("--version");
  ASSERT_EQ(v.status, 0);
  EXPECT_EQ(v.out.rfind("flashcov ", 0), 0u) << v.out;
  const std::string version = v.out.substr(9, v.out.size() - 10);
  EXPECT_NE(test::ReadText(out / "run.json").find("\"version\": \"" + version + "\""),
            std::string::npos)
      << version;
}

TEST(Cli, ModelPrintsDerivedRanges) {
  CliScene s;
  const auto r = RunCli("model " + s.scene.string() + " --depth 1.37");
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_NEAR(JsonNumber(r.out, "R_c"), 1.49896229, 1e-8);
  EXPECT_NEAR(JsonNumber(r.out, "z_max"), 15, 0);
  EXPECT_NE(r.out.find("\"z_h\": null"), std::string::npos);  // no R_d: infinite
  EXPECT_NEAR(JsonNumber(r.out, "R_h"), 2 * 1.37 * 1.0 / 64, 1e-12);
}

TEST(Cli, ValidateSummarises) {
  CliScene s;
  const auto r = RunCli("validate " + s.scene.string());
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_NE(r.out.find("task points: 3204"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("sensors: 3"), std::string::npos);
}

}  // namespace
}  // namespace flashcov

namespace flashcov {
namespace {

TEST(CliOptimize, TrajectoryAndOptimizedSceneReproduceH) {
  CliScene s;
  const fs::path out = s.dir / "opt";
  const auto r =
      RunCli("optimize " + s.scene.string() + " --out " + out.string() + " --duration 1 --quiet");
  ASSERT_EQ(r.status, 0) << r.err;
  const auto rows = ReadCsv(test::ReadText(out / "trajectory.csv"));
  ASSERT_EQ(rows.size(), 1u + 11u);  // header + t = 0 … 1 s in steps of 0.1 s
  EXPECT_EQ(rows[0][0], "t");
  EXPECT_EQ(rows[0][4], "x_0");
  EXPECT_EQ(rows[0][9], "gamma_0");
  EXPECT_EQ(rows[0].size(), 4u + 6u * 3u);
  EXPECT_EQ(rows.back()[0], "1");
  const double H_final = JsonNumber(test::ReadText(out / "report.json"), "H");
  EXPECT_NEAR(std::stod(rows.back()[1]), H_final, 1e-12 * H_final);
  // optimized.yaml is a complete scene: evaluating it reproduces H (apps/README.md: to 1e-9).
  const fs::path again = s.dir / "again";
  const auto e = RunCli("evaluate " + (out / "optimized.yaml").string() + " --out " +
                        again.string() + " --quiet");
  ASSERT_EQ(e.status, 0) << e.err;
  const double H_again = JsonNumber(test::ReadText(again / "report.json"), "H");
  EXPECT_NEAR(H_again, H_final, 1e-9 * H_final);
  EXPECT_EQ(test::ReadText(out / "optimized.yaml").find("random_init"), std::string::npos);
}

TEST(CliOptimize, RandomInitAndZeroSensorRules) {
  CliScene s;
  std::string t = test::ReadText(s.scene);
  const auto at = t.find("sensors:");
  std::string no_sensors = t.substr(0, at) + "sensors: []\n";
  test::WriteText(s.dir / "none.yaml", no_sensors);
  // evaluate and plain optimize refuse a scene without sensors.
  auto r =
      RunCli("evaluate " + (s.dir / "none.yaml").string() + " --out " + (s.dir / "o1").string());
  EXPECT_EQ(r.status, 2);
  EXPECT_NE(r.err.find("sensors"), std::string::npos) << r.err;
  r = RunCli("optimize " + (s.dir / "none.yaml").string() + " --out " + (s.dir / "o2").string());
  EXPECT_EQ(r.status, 2);
  // random_init generates them, deterministically for a seed.
  test::WriteText(s.dir / "rand.yaml",
                  no_sensors +
                      "optimize:\n  random_init: {seed: 3, count: 4, model: wide, box: {min: [5, "
                      "5, 5], max: [15, 15, 7]},\n"
                      "                rotation_deg: [180, 0, 0], jitter_deg: 10}\n");
  std::string first;
  for (int i = 0; i < 2; ++i) {
    const fs::path out = s.dir / ("rand" + std::to_string(i));
    r = RunCli("optimize " + (s.dir / "rand.yaml").string() + " --out " + out.string() +
               " --duration 0.3 --quiet");
    ASSERT_EQ(r.status, 0) << r.err;
    const std::string traj = test::ReadText(out / "trajectory.csv");
    EXPECT_EQ(ReadCsv(traj)[0].size(), 4u + 6u * 4u);
    if (i == 0)
      first = traj;
    else
      EXPECT_EQ(traj, first);
  }
}

TEST(CliOptimize, GreedyFromCandidatesFile) {
  CliScene s;
  test::WriteText(s.dir / "cand.yaml",
                  "sensors:\n"
                  "  - {model: wide, position: [5, 5, 6], rotation_deg: [180, 0, 0]}\n"
                  "  - {model: wide, position: [15, 5, 6], rotation_deg: [180, 0, 0]}\n"
                  "  - {model: wide, position: [5, 15, 6], rotation_deg: [180, 0, 0]}\n"
                  "  - {model: wide, position: [15, 15, 6], rotation_deg: [180, 0, 0]}\n"
                  "  - {model: wide, position: [15, 15, 2], rotation_deg: [180, 0, 0]}\n");
  std::string t = test::ReadText(s.scene);
  t += "optimize:\n  candidates: cand.yaml\n  target_covered_fraction: 0.99\n  max_sensors: 3\n";
  test::WriteText(s.dir / "greedy.yaml", t);
  const fs::path out = s.dir / "greedy";
  const auto r = RunCli("optimize " + (s.dir / "greedy.yaml").string() + " --method greedy --out " +
                        out.string() + " --quiet");
  ASSERT_EQ(r.status, 0) << r.err;
  const auto rows = ReadCsv(test::ReadText(out / "greedy.csv"));
  ASSERT_EQ(rows.size(), 4u);  // header + 3 picks (max_sensors)
  EXPECT_EQ(rows[0], (std::vector<std::string>{"count", "covered_fraction", "H", "added",
                                               "covered_weighted_fraction"}));
  for (std::size_t i = 1; i < rows.size(); ++i)
    EXPECT_EQ(rows[i][4], rows[i][1]);  // no relevance boxes: the two fractions are the same
  for (std::size_t i = 2; i < rows.size(); ++i)
    EXPECT_GE(std::stod(rows[i][1]), std::stod(rows[i - 1][1]));
  EXPECT_FALSE(fs::exists(out / "trajectory.csv"));  // not refined
  const std::string opt = test::ReadText(out / "optimized.yaml");
  EXPECT_EQ(std::count(opt.begin(), opt.end(), '{') >= 3, true);
}

}  // namespace
}  // namespace flashcov

namespace flashcov {
namespace {

// Issue #7's catalogue of bad meshes: each is exit 2, one line naming the mesh file, no output.
TEST(CliBadInput, BrokenMeshesAreOneLineErrors) {
  CliScene s;
  const std::string good = test::ReadText(s.scene);
  struct Case {
    const char* name;
    std::string bytes;
    const char* must_name;
  };
  std::string garbage(4096, '\0');
  for (std::size_t i = 0; i < garbage.size(); ++i)
    garbage[i] = static_cast<char>((i * 2654435761u) >> 13);
  const std::vector<Case> cases = {
      {"empty.obj", "", "empty"},
      {"zero.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\n", "no triangles"},
      {"range.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n", "line 4"},
      {"far.obj", "v 0 0 0\nv 1 0 0\nv 2e7 1 0\nf 1 2 3\n", "1e7"},
      {"garbage.ply",
       "ply\nformat binary_little_endian 1.0\nelement vertex 100\nproperty float x\n"
       "property float y\nproperty float z\nelement face 100\n"
       "property list uchar int vertex_indices\nend_header\n" +
           std::string(50, 'x'),
       "garbage.ply"},
      {"noise.ply", garbage, "noise.ply"},
      {"noise.obj", "v 0 0 0\n" + garbage, "noise.obj"},
  };
  for (const Case& c : cases) {
    test::WriteText(s.dir / c.name, c.bytes);
    std::string t = good;
    t.replace(t.find("city.obj"), 8, c.name);
    const fs::path scene = s.dir / (std::string(c.name) + ".yaml");
    test::WriteText(scene, t);
    const fs::path out = s.dir / (std::string("out_") + c.name);
    const auto r = RunCli("evaluate " + scene.string() + " --out " + out.string());
    EXPECT_EQ(r.status, 2) << c.name << ": " << r.err;
    EXPECT_EQ(test::CountLines(r.err), 1) << c.name << ": " << r.err;
    EXPECT_NE(r.err.find(c.name), std::string::npos) << r.err;
    EXPECT_NE(r.err.find(c.must_name), std::string::npos) << r.err;
    EXPECT_FALSE(fs::exists(out)) << c.name << ": no output folder for a failed run";
  }
}

TEST(CliBadInput, NanVerticesAreSkippedWithAWarning) {
  CliScene s;
  std::string obj = test::ReadText(s.dir / "city.obj");
  obj = "v nan 0 0\nv 1 0 0\nv 0 1 nan\n" + obj;  // 3 new vertices at the front: shift indices
  // Re-index the faces of the original mesh by 3 and add one face on the NaN vertices.
  std::istringstream in(obj);
  std::string line, fixed;
  while (std::getline(in, line)) {
    if (line.rfind("f ", 0) == 0) {
      std::istringstream ls(line.substr(2));
      int a, b, c;
      ls >> a >> b >> c;
      line =
          "f " + std::to_string(a + 3) + " " + std::to_string(b + 3) + " " + std::to_string(c + 3);
    }
    fixed += line + "\n";
  }
  fixed += "f 1 2 3\n";
  test::WriteText(s.dir / "city.obj", fixed);
  const fs::path out = s.dir / "nan_out";
  const auto r = RunCli("evaluate " + s.scene.string() + " --out " + out.string() + " --quiet");
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_NE(r.err.find("skipped 1 degenerate"), std::string::npos) << r.err;
  EXPECT_NEAR(JsonNumber(test::ReadText(out / "report.json"), "skipped_triangles"), 1, 0);
}

}  // namespace
}  // namespace flashcov

namespace flashcov {
namespace {

TEST(CliBundled, EveryBundledSceneValidates) {
  int n = 0;
  for (const auto& e : fs::directory_iterator(fs::path(FLASHCOV_SOURCE_DIR) / "data/scenes")) {
    if (e.path().extension() != ".yaml") continue;
    const auto r = RunCli("validate " + e.path().string());
    EXPECT_EQ(r.status, 0) << e.path() << "\n" << r.err;
    ++n;
  }
  EXPECT_GE(n, 3);
}

TEST(CliOptimize, EarlyStopAndGreedyGridWithRefine) {
  CliScene s;
  std::string t = test::ReadText(s.scene);
  // Early stop: a window of 0.5 s with a tolerance no step can beat stops at t = 0.5 s.
  test::WriteText(s.dir / "stop.yaml", t + "optimize:\n  stop: {window: 0.5, rel_tol: 0.5}\n");
  const fs::path out = s.dir / "stop";
  auto r = RunCli("optimize " + (s.dir / "stop.yaml").string() + " --out " + out.string() +
                  " --duration 5 --quiet");
  ASSERT_EQ(r.status, 0) << r.err;
  auto rows = ReadCsv(test::ReadText(out / "trajectory.csv"));
  EXPECT_EQ(rows.back()[0], "0.5");
  // Greedy on a candidate grid (2 × 2 positions × 2 orientations), then refined by the law.
  const auto at = t.find("sensors:");
  test::WriteText(s.dir / "grid.yaml",
                  t.substr(0, at) +
                      "sensors: []\noptimize:\n  duration: 0.3\n  refine: true\n  max_sensors: 2\n"
                      "  candidate_grid: {model: wide, box: {min: [5, 5, 6], max: [15, 15, 6]}, "
                      "step: [10, 10, 0],\n"
                      "                   rotations_deg: [[180, 0, 0], [160, 0, 0]]}\n");
  const fs::path g = s.dir / "grid";
  r = RunCli("optimize " + (s.dir / "grid.yaml").string() + " --method greedy --out " + g.string() +
             " --quiet");
  ASSERT_EQ(r.status, 0) << r.err;
  rows = ReadCsv(test::ReadText(g / "greedy.csv"));
  ASSERT_EQ(rows.size(), 3u);
  for (std::size_t i = 1; i < rows.size(); ++i) {
    const int added = std::stoi(rows[i][3]);
    EXPECT_GE(added, 0);
    EXPECT_LT(added, 8);
  }
  rows = ReadCsv(test::ReadText(g / "trajectory.csv"));
  EXPECT_EQ(rows.size(), 1u + 4u);      // refined: t = 0, 0.1, 0.2, 0.3
  EXPECT_EQ(rows[0].size(), 4u + 12u);  // two sensors
}

}  // namespace
}  // namespace flashcov
