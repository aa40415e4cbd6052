// Choosing outputs (apps/README.md, "Choosing outputs"): --outputs LIST and the scene's
// output.files pick what evaluate, optimize and depth write; report is always written; the
// manifest removes what a previous, fuller run wrote; run.json times each output written;
// bench --outputs times them in one whole run.
#include <gtest/gtest.h>

#include <regex>
#include <set>

#include "engine/images/viewer.h"
#include "test_util.h"

namespace flashcov {
namespace {

namespace fs = std::filesystem;

using test::RunCli;
using Names = std::set<std::string>;

// Every regular file under `dir` (relative, hidden ones too) but the lock.
Names Files(const fs::path& dir) {
  Names n;
  if (!fs::exists(dir)) return n;
  for (const auto& e : fs::recursive_directory_iterator(dir))
    if (e.is_regular_file() && e.path().filename() != "lock")
      n.insert(fs::relative(e.path(), dir).string());
  return n;
}

// The keys of the object after "key": in a JSON text written by JsonWriter (one key a line,
// indented by depth), in their order, without those of objects inside it; empty when absent.
std::vector<std::string> ObjectKeys(const std::string& json, const std::string& key) {
  std::vector<std::string> keys;
  const std::size_t at = json.find("\"" + key + "\": {");
  if (at == std::string::npos) return keys;
  const std::regex re("\n( *)(\"([a-z_]+)\": |\\})");
  std::size_t indent = std::string::npos;
  for (auto it = std::sregex_iterator(json.begin() + static_cast<long>(at), json.end(), re);
       it != std::sregex_iterator(); ++it) {
    const std::size_t depth = (*it)[1].length();
    if (indent == std::string::npos) indent = depth;
    if (depth < indent) break;  // the object's closing brace
    if (depth == indent && (*it)[3].matched) keys.push_back((*it)[3]);
  }
  return keys;
}

// A ground with a wall and a box seen by two sensors, with an optional output section.
struct SelectScene {
  fs::path dir = test::TempDir("select");
  fs::path scene = dir / "scene.yaml";
  explicit SelectScene(const std::string& output_extra = "") { Write(output_extra); }
  void Write(const std::string& output_extra) const {
    test::WriteText(dir / "city.obj", test::ObjText(test::WallAndBoxCity()));
    test::WriteText(scene,
                    "scene:\n  mesh: city.obj\n" + test::kWideModelAndApplication + R"(sensors:
  - {model: wide, position: [5, 5, 6], rotation_deg: [180, 0, 0]}
  - {model: wide, position: [14, 8, 7], look_at: [14, 14, 0]}
optimize:
  candidate_grid: {model: wide, box: {min: [5, 5, 6], max: [15, 15, 6]}, step: [10, 10, 0],
                   rotations_deg: [[180, 0, 0]]}
  max_sensors: 2
output:
  heatmap: {resolution: 0.25}
)" + output_extra);
  }
  std::string Cmd(const std::string& command, const fs::path& out, const std::string& extra) const {
    return command + " " + scene.string() + " --out " + out.string() + " --quiet " + extra;
  }
  ~SelectScene() { fs::remove_all(dir); }
};

const Names kReport = {"report.json", "run.json", ".flashcov/evaluate.json"};

Names With(Names n, const Names& more) {
  n.insert(more.begin(), more.end());
  return n;
}

// The viewer's files, in the default set where the build made its page (apps/viewer).
const bool kHasViewer = !FindViewerPage().empty();
const Names kViewer = kHasViewer ? Names{"viewer.html", "viewer_data.js"} : Names{};
const Names kEveryOutput = With(kViewer, {"heatmap.png", "sensor_0.png", "sensor_1.png",
                                          "coverage.ply", "sensors.ply", "sensors.csv"});

TEST(SelectOutputs, ReportAloneWritesReportAndRunJson) {
  SelectScene s;
  const fs::path out = s.dir / "out";
  const auto r = RunCli(s.Cmd("evaluate", out, "--outputs report"));
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_EQ(Files(out), kReport);
  const std::string manifest = test::ReadText(out / ".flashcov" / "evaluate.json");
  EXPECT_NE(manifest.find("\"files\": [\n    \"report.json\",\n    \"run.json\"\n  ]"),
            std::string::npos)
      << manifest;
}

TEST(SelectOutputs, NamedOutputsAreWrittenWithTheReport) {
  SelectScene s;
  const fs::path out = s.dir / "out";
  const auto r = RunCli(s.Cmd("evaluate", out, "--outputs heatmap,coverage_ply"));
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_EQ(Files(out), With(kReport, {"heatmap.png", "coverage.ply"}));
  // Spaces around the names and a repeated name change nothing.
  const fs::path out2 = s.dir / "out2";
  ASSERT_EQ(RunCli(s.Cmd("evaluate", out2, "--outputs ' sensor_maps , report,sensor_maps'")).status,
            0);
  EXPECT_EQ(Files(out2), With(kReport, {"sensor_0.png", "sensor_1.png"}));
}

TEST(SelectOutputs, TheScenesListIsUsedAndTheCommandLineWins) {
  // trajectory and depth are other commands' names: ignored by evaluate when the scene names them.
  SelectScene s("  files: [sensors_ply, trajectory, depth]\n");
  const fs::path out = s.dir / "out";
  auto r = RunCli(s.Cmd("evaluate", out, ""));
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_EQ(Files(out), With(kReport, {"sensors.ply"}));
  r = RunCli(s.Cmd("evaluate", out, "--outputs sensor_maps"));
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_EQ(Files(out), With(kReport, {"sensor_0.png", "sensor_1.png"}));
  // Without either, every output.
  s.Write("");
  r = RunCli(s.Cmd("evaluate", out, ""));
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_EQ(Files(out), With(kReport, kEveryOutput));
}

TEST(SelectOutputs, UnknownOrForeignNamesOnTheCommandLineExitTwoWritingNothing) {
  SelectScene s;
  const fs::path out = s.dir / "out", fresh = s.dir / "fresh";
  ASSERT_EQ(RunCli(s.Cmd("evaluate", out, "")).status, 0);
  const Names before = Files(out);
  const std::string report = test::ReadText(out / "report.json");
  struct Case {
    std::string command, list, says, names;
  };
  const std::string evaluate_names =
      "report, heatmap, sensor_maps, geo, coverage_ply, sensors_ply, sensors_csv, viewer";
  const std::vector<Case> cases = {
      {"evaluate", "report,bogus", "unknown output 'bogus'", evaluate_names},
      {"evaluate", "heatmap,", "comma-separated list", evaluate_names},
      {"evaluate", "trajectory", "evaluate does not write 'trajectory'", evaluate_names},
      {"evaluate", "depth", "evaluate does not write 'depth'", evaluate_names},
      {"optimize", "sensor_maps", "optimize does not write 'sensor_maps'",
       "report, heatmap, trajectory, optimized_scene"},
      {"depth", "heatmap", "depth does not write 'heatmap'", "report, depth"},
  };
  for (const Case& c : cases) {
    const std::string extra =
        "--outputs '" + c.list + "'" + (c.command == "depth" ? " --sensor 0" : "");
    for (const fs::path& dir : {out, fresh}) {
      const auto r = RunCli(s.Cmd(c.command, dir, extra));
      EXPECT_EQ(r.status, 2) << c.command << " " << c.list << "\n" << r.err;
      EXPECT_EQ(test::CountLines(r.err), 1) << r.err;
      EXPECT_NE(r.err.find(c.says), std::string::npos) << r.err;
      EXPECT_NE(r.err.find(c.command + " writes " + c.names), std::string::npos) << r.err;
    }
    EXPECT_EQ(Files(out), before) << c.list;
    EXPECT_FALSE(fs::exists(fresh)) << c.list;
  }
  EXPECT_EQ(test::ReadText(out / "report.json"), report);
}

TEST(SelectOutputs, FewerOutputsRemoveOnlyThePreviousSetsOtherFiles) {
  SelectScene s;
  const fs::path out = s.dir / "out";
  ASSERT_EQ(RunCli(s.Cmd("evaluate", out, "--threads 2")).status, 0);
  const std::string heatmap = test::ReadText(out / "heatmap.png");
  // A user's file and another command's outputs in the same folder stay.
  test::WriteText(out / "notes.txt", "mine");
  ASSERT_EQ(RunCli(s.Cmd("depth", out, "--sensor 0")).status, 0);
  const Names others = {"notes.txt", "depth_0.png", "depth_0.json", "depth_0_preview.png",
                        ".flashcov/depth_0.json"};
  ASSERT_EQ(Files(out), With(With(kReport, others), kEveryOutput));
  ASSERT_EQ(RunCli(s.Cmd("evaluate", out, "--threads 2 --outputs heatmap")).status, 0);
  EXPECT_EQ(Files(out), With(With(kReport, others), {"heatmap.png"}));
  EXPECT_EQ(test::ReadText(out / "heatmap.png"), heatmap);
  EXPECT_EQ(test::ReadText(out / "notes.txt"), "mine");
  const std::string manifest = test::ReadText(out / ".flashcov" / "evaluate.json");
  EXPECT_EQ(manifest.find("coverage.ply"), std::string::npos) << manifest;
  // And back to the whole set.
  ASSERT_EQ(RunCli(s.Cmd("evaluate", out, "")).status, 0);
  EXPECT_TRUE(fs::exists(out / "coverage.ply"));
  EXPECT_TRUE(fs::exists(out / "sensor_1.png"));
}

// A flashcov built without node has no viewer's page (apps/viewer/README.md; FLASHCOV_VIEWER_DIR
// pointing at an empty folder stands for it): the default set goes without the viewer's files,
// saying so in one line, and a list naming `viewer` exits 2 in one line, writing nothing.
TEST(SelectOutputs, WithoutTheViewersPageTheDefaultSkipsItAndNamingItExitsTwo) {
  SelectScene s;
  const fs::path out = s.dir / "out", fresh = s.dir / "fresh", empty = s.dir / "no_page";
  fs::create_directories(empty);
  const std::string env = "FLASHCOV_VIEWER_DIR=" + empty.string();
  auto r = RunCli(s.Cmd("evaluate", out, ""), env);
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_EQ(Files(out), With(kReport, {"heatmap.png", "sensor_0.png", "sensor_1.png",
                                       "coverage.ply", "sensors.ply", "sensors.csv"}));
  EXPECT_EQ(test::CountLines(r.err), 1) << r.err;
  EXPECT_NE(r.err.find("viewer: this flashcov was built without node"), std::string::npos) << r.err;
  const std::string run = test::ReadText(out / "run.json");
  EXPECT_EQ(ObjectKeys(run, "outputs"),
            (std::vector<std::string>{"report", "coverage_ply", "sensors_ply", "sensors_csv",
                                      "heatmap", "sensor_maps"}));
  for (const fs::path& dir : {out, fresh}) {
    const Names before = Files(dir);
    r = RunCli(s.Cmd("evaluate", dir, "--outputs report,viewer"), env);
    EXPECT_EQ(r.status, 2) << r.err;
    EXPECT_EQ(test::CountLines(r.err), 1) << r.err;
    EXPECT_NE(r.err.find("viewer: this flashcov was built without node"), std::string::npos)
        << r.err;
    EXPECT_EQ(Files(dir), before);
  }
  EXPECT_FALSE(fs::exists(fresh));
}

TEST(SelectOutputs, RunJsonTimesExactlyTheOutputsWritten) {
  SelectScene s;
  const fs::path out = s.dir / "out";
  struct Case {
    std::string extra;
    std::vector<std::string> keys;
  };
  std::vector<std::string> every = {"report",      "coverage_ply", "sensors_ply",
                                    "sensors_csv", "heatmap",      "sensor_maps"};
  if (kHasViewer) every.emplace_back("viewer");
  const std::vector<Case> cases = {
      {"", every},
      {"--outputs sensors_csv", {"report", "sensors_csv"}},
      {"--outputs report", {"report"}},
      {"--outputs sensor_maps,sensors_ply", {"report", "sensors_ply", "sensor_maps"}},
      {"--outputs coverage_ply --per-point " + (s.dir / "p.csv").string(),
       {"report", "coverage_ply", "per_point"}},
  };
  for (const Case& c : cases) {
    const auto r = RunCli(s.Cmd("evaluate", out, c.extra));
    ASSERT_EQ(r.status, 0) << r.err;
    const std::string run = test::ReadText(out / "run.json");
    EXPECT_EQ(ObjectKeys(run, "outputs"), c.keys) << c.extra << "\n" << run;
    const std::vector<std::string> timings = ObjectKeys(run, "timings_s");
    const std::vector<std::string> kept = {"load",  "bvh",    "evaluate", "gradient",
                                           "write", "images", "outputs"};
    EXPECT_EQ(timings, kept) << run;
    for (const std::string& k : c.keys) {
      std::smatch m;
      ASSERT_TRUE(std::regex_search(run, m, std::regex("\"" + k + "\": ([0-9.e+-]+)"))) << k;
      EXPECT_GE(std::stod(m[1]), 0) << k;
    }
  }
}

TEST(SelectOutputs, ReportBytesDoNotDependOnTheOutputs) {
  SelectScene s;
  const fs::path all = s.dir / "all", only = s.dir / "only";
  ASSERT_EQ(RunCli(s.Cmd("evaluate", all, "--threads 2 --gradient")).status, 0);
  ASSERT_EQ(RunCli(s.Cmd("evaluate", only, "--threads 2 --gradient --outputs report")).status, 0);
  EXPECT_EQ(test::ReadText(only / "report.json"), test::ReadText(all / "report.json"));
  // Without maps and occlusion no BVH is built, and the report is still the same.
  ASSERT_EQ(RunCli(s.Cmd("evaluate", all, "--threads 2 --no-occlusion")).status, 0);
  ASSERT_EQ(RunCli(s.Cmd("evaluate", only, "--threads 2 --no-occlusion --outputs report")).status,
            0);
  EXPECT_EQ(test::ReadText(only / "report.json"), test::ReadText(all / "report.json"));
  EXPECT_NE(test::ReadText(only / "run.json").find("\"bvh\": 0,"), std::string::npos);
  EXPECT_EQ(test::ReadText(all / "run.json").find("\"bvh\": 0,"), std::string::npos);
}

TEST(SelectOutputs, OptimizeWritesTheChosenOutputs) {
  SelectScene s;
  const fs::path out = s.dir / "out";
  const Names report = {"report.json", "run.json", ".flashcov/optimize.json"};
  auto r = RunCli(s.Cmd("optimize", out, "--duration 0.2"));
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_EQ(Files(out), With(report, {"trajectory.csv", "history.png", "before.png", "after.png",
                                      "optimized.yaml"}));
  EXPECT_EQ(ObjectKeys(test::ReadText(out / "run.json"), "outputs"),
            (std::vector<std::string>{"trajectory", "heatmap", "optimized_scene", "report"}));
  r = RunCli(s.Cmd("optimize", out, "--duration 0.2 --outputs report"));
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_EQ(Files(out), report);
  EXPECT_EQ(ObjectKeys(test::ReadText(out / "run.json"), "outputs"),
            std::vector<std::string>{"report"});
  r = RunCli(s.Cmd("optimize", out, "--duration 0.2 --outputs heatmap,optimized_scene"));
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_EQ(Files(out), With(report, {"before.png", "after.png", "optimized.yaml"}));
  // Greedy without refine writes greedy.csv as its trajectory, and no trajectory.csv.
  r = RunCli(s.Cmd("optimize", out, "--method greedy --outputs trajectory"));
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_EQ(Files(out), With(report, {"greedy.csv", "greedy.png"}));
  // From the scene: evaluate's names are ignored.
  s.Write("  files: [sensor_maps, heatmap]\n");
  r = RunCli(s.Cmd("optimize", out, "--duration 0.2"));
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_EQ(Files(out), With(report, {"before.png", "after.png"}));
}

TEST(SelectOutputs, DepthWritesItsImagesOnlyWhenChosen) {
  SelectScene s("  files: [report, heatmap, depth]\n");
  const fs::path out = s.dir / "out";
  const Names depth = {"depth_1.png", "depth_1.json", "depth_1_preview.png",
                       ".flashcov/depth_1.json"};
  auto r = RunCli(s.Cmd("depth", out, "--sensor 1"));
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_EQ(Files(out), depth);
  const std::string png = test::ReadText(out / "depth_1.png");
  r = RunCli(s.Cmd("depth", out, "--sensor 1 --outputs depth"));
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_EQ(test::ReadText(out / "depth_1.png"), png);
  // `report` alone: depth has no report file, so the set is empty and the old images go.
  r = RunCli(s.Cmd("depth", out, "--sensor 1 --outputs report"));
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_EQ(Files(out), Names{".flashcov/depth_1.json"});
  // A scene list without depth: nothing either.
  s.Write("  files: [report, coverage_ply]\n");
  r = RunCli(s.Cmd("depth", out, "--sensor 1"));
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_EQ(Files(out), Names{".flashcov/depth_1.json"});
}

TEST(SelectOutputs, EveryCommandsHelpNamesTheOption) {
  for (const char* command : {"evaluate", "optimize", "depth", "bench"}) {
    const auto r = RunCli(std::string(command) + " --help");
    EXPECT_EQ(r.status, 0);
    EXPECT_NE(r.out.find("--outputs LIST"), std::string::npos) << command << "\n" << r.out;
  }
}

TEST(SelectOutputs, BenchTimesTheChosenOutputsInOneWholeRun) {
  SelectScene s;
  const fs::path tmp = s.dir / "tmp", json = s.dir / "bench.json";
  fs::create_directories(tmp);
  const auto r = RunCli("bench " + s.scene.string() + " --repeat 1 --threads 1 --quiet --json " +
                            json.string() + " --outputs coverage_ply,heatmap",
                        "TMPDIR=" + tmp.string());
  ASSERT_EQ(r.status, 0) << r.err;
  const std::string j = test::ReadText(json);
  EXPECT_EQ(ObjectKeys(j, "outputs_s"),
            (std::vector<std::string>{"report", "coverage_ply", "heatmap"}))
      << j;
  std::smatch m;
  ASSERT_TRUE(std::regex_search(j, m, std::regex("\"whole_s\": ([0-9.e+-]+)")));
  EXPECT_GT(std::stod(m[1]), 0);
  EXPECT_NE(r.out.find("whole"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("coverage_ply"), std::string::npos) << r.out;
  EXPECT_TRUE(fs::is_empty(tmp));  // the run's folder is gone
  // A bad name is refused before the benchmark runs.
  const auto bad = RunCli("bench " + s.scene.string() + " --repeat 1 --outputs trajectory");
  EXPECT_EQ(bad.status, 2);
  EXPECT_NE(bad.err.find("bench writes report, heatmap"), std::string::npos) << bad.err;
  EXPECT_TRUE(bad.out.empty()) << bad.out;
}

}  // namespace
}  // namespace flashcov
