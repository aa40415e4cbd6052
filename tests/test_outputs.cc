// The output guarantees (engine/base/atomic_file.h): a folder holds the whole old set of a
// command's outputs or the whole new one, whatever fails or kills the run; nothing but the
// command's own files is touched; outputs that are inputs are refused before any work.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <spawn.h>
#include <sys/file.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <map>
#include <thread>

#include "engine/base/atomic_file.h"
#include "engine/base/cancel.h"
#include "engine/images/viewer.h"
#include "test_util.h"

extern char** environ;

namespace flashcov {
namespace {
namespace fs = std::filesystem;

using test::RunCli;
using Snapshot = std::map<std::string, std::string>;  // relative path -> bytes

// Every file under `dir` (hidden ones too) but the lock, whose bytes name the last run's pid.
Snapshot Snap(const fs::path& dir) {
  Snapshot s;
  if (!fs::exists(dir)) return s;
  for (const auto& e : fs::recursive_directory_iterator(dir)) {
    if (!e.is_regular_file()) continue;
    const std::string rel = fs::relative(e.path(), dir).string();
    if (rel == ".flashcov/lock") continue;
    s[rel] = test::ReadText(e.path());
  }
  return s;
}

// The names whose bytes differ (or that only one side has): what a failure message shows.
std::string Diff(const Snapshot& a, const Snapshot& b) {
  std::string d;
  for (const auto& [k, bytes] : a)
    if (!b.count(k) || b.at(k) != bytes) d += " " + k;
  for (const auto& [k, bytes] : b)
    if (!a.count(k)) d += " +" + k;
  return d;
}

// Names of the visible (not hidden) files: the outputs a user sees.
std::vector<std::string> Visible(const Snapshot& s) {
  std::vector<std::string> v;
  for (const auto& [k, bytes] : s)
    if (k[0] != '.') v.push_back(k);
  return v;
}

// Leftovers of any run: staging folders and temporaries beside external targets.
std::vector<std::string> Leftovers(const fs::path& dir) {
  std::vector<std::string> v;
  for (const auto& e : fs::recursive_directory_iterator(dir))
    if (e.path().filename().string().find(".flashcov-tmp-") != std::string::npos ||
        e.path().filename().string().find(".flashcov-old-") != std::string::npos)
      v.push_back(e.path().string());
  return v;
}

// A small scene with `sensors` sensors (1 to 3) over a ground with a wall and a box.
struct OutScene {
  fs::path dir;
  fs::path scene;
  explicit OutScene(int sensors = 3, const std::string& name = "outs") {
    dir = test::TempDir(name);
    test::WriteText(dir / "city.obj", test::ObjText(test::WallAndBoxCity()));
    scene = dir / "scene.yaml";
    Write(sensors);
  }
  void Write(int sensors, const std::string& mesh = "city.obj", double x0 = 5) const {
    const char* poses[3] = {"position: [X0, 5, 6], rotation_deg: [180, 0, 0]",
                            "position: [14, 8, 7], look_at: [14, 14, 0]",
                            "position: [4, 16, 5], rotation_deg: [200, 10, 30]"};
    std::string list;
    for (int i = 0; i < sensors; ++i) list += std::string("  - {model: wide, ") + poses[i] + "}\n";
    list = test::Sub(list, "X0", std::to_string(x0));
    test::WriteText(scene, "scene:\n  mesh: " + mesh + "\n" + test::kWideModelAndApplication +
                               "sensors:\n" + list + "output:\n  heatmap: {resolution: 0.2}\n");
  }
  ~OutScene() { fs::remove_all(dir); }
};

std::string Evaluate(const OutScene& s, const fs::path& out, const std::string& extra = "") {
  return "evaluate " + s.scene.string() + " --out " + out.string() + " --quiet " + extra;
}

TEST(OutputSet, ManifestListsTheSetAndFewerSensorsRemoveOnlyTheOldOnesFiles) {
  OutScene s(3);
  const fs::path out = s.dir / "out";
  ASSERT_EQ(RunCli(Evaluate(s, out)).status, 0);
  const std::string manifest = test::ReadText(out / ".flashcov" / "evaluate.json");
  for (const char* f :
       {"\"report.json\"", "\"run.json\"", "\"coverage.ply\"", "\"sensor_2.png\"", "scene_sha256"})
    EXPECT_NE(manifest.find(f), std::string::npos) << f;
  // A user's file, a file the manifest does not list that looks like an output, and another
  // command's outputs in the same folder.
  test::WriteText(out / "notes.txt", "mine");
  test::WriteText(out / "sensor_9.png", "not flashcov's");
  ASSERT_EQ(
      RunCli("depth " + s.scene.string() + " --sensor 0 --out " + out.string() + " --quiet").status,
      0);
  const std::string depth_png = test::ReadText(out / "depth_0.png");
  s.Write(2);
  ASSERT_EQ(RunCli(Evaluate(s, out)).status, 0);
  EXPECT_FALSE(fs::exists(out / "sensor_2.png"));
  EXPECT_TRUE(fs::exists(out / "sensor_1.png"));
  EXPECT_EQ(test::ReadText(out / "notes.txt"), "mine");
  EXPECT_EQ(test::ReadText(out / "sensor_9.png"), "not flashcov's");
  EXPECT_EQ(test::ReadText(out / "depth_0.png"), depth_png);
  EXPECT_TRUE(Leftovers(s.dir).empty());
}

TEST(OutputSet, OutIntoTheScenesOwnFolderTouchesNoInput) {
  OutScene s(2);
  const std::string mesh = test::ReadText(s.dir / "city.obj"), yaml = test::ReadText(s.scene);
  test::WriteText(s.dir / "README.txt", "a user's file");
  const std::string cmd =
      "cd " + s.dir.string() + " && " + FLASHCOV_BINARY + " evaluate scene.yaml --out . --quiet";
  ASSERT_EQ(std::system(cmd.c_str()), 0);
  ASSERT_EQ(std::system(cmd.c_str()), 0);
  EXPECT_EQ(test::ReadText(s.dir / "city.obj"), mesh);
  EXPECT_EQ(test::ReadText(s.scene), yaml);
  EXPECT_EQ(test::ReadText(s.dir / "README.txt"), "a user's file");
  EXPECT_TRUE(fs::exists(s.dir / "report.json"));
  EXPECT_TRUE(Leftovers(s.dir).empty());
}

TEST(OutputSet, OutputsThatAreInputsOrFoldersAreRefusedBeforeAnyWork) {
  OutScene s(2);
  const fs::path out = s.dir / "out";
  ASSERT_EQ(RunCli(Evaluate(s, out)).status, 0);
  const Snapshot before = Snap(s.dir);
  fs::create_directories(s.dir / "a_folder");
  const Snapshot with_folder = Snap(s.dir);
  struct Case {
    std::string extra, names;
  };
  const std::vector<Case> cases = {
      {"--per-point " + s.scene.string(), "would overwrite an input"},
      {"--per-point " + (s.dir / "city.obj").string(), "would overwrite an input"},
      {"--per-point " + (out / "report.json").string(), "one of the files the run writes"},
      {"--per-point " + (out / "sensor_1.png").string(), "one of the files the run writes"},
      {"--per-point " + (s.dir / "a_folder").string(), "existing folder"},
      {"--per-point " + (out / ".flashcov" / "x.csv").string(), "bookkeeping"},
      {"--per-point " + (s.dir / "no_such_dir" / "p.csv").string(), "does not exist"},
  };
  for (const Case& c : cases) {
    const auto r = RunCli(Evaluate(s, out, c.extra));
    EXPECT_EQ(r.status, 2) << c.extra << "\n" << r.err;
    EXPECT_EQ(test::CountLines(r.err), 1) << r.err;
    EXPECT_NE(r.err.find(c.names), std::string::npos) << r.err;
    EXPECT_EQ(Snap(s.dir), with_folder) << c.extra;
  }
  // --out naming the scene's folder while the mesh is called like an output.
  fs::remove_all(s.dir / "a_folder");
  fs::rename(s.dir / "city.obj", s.dir / "coverage.ply.obj");
  test::WriteText(s.dir / "coverage.ply", test::ReadText(s.dir / "coverage.ply.obj"));
  s.Write(2, "coverage.ply");
  // (an OBJ named .ply fails to parse anyway: what matters is that it is refused first, intact)
  const std::string mesh = test::ReadText(s.dir / "coverage.ply");
  const auto r = RunCli("evaluate " + s.scene.string() + " --out " + s.dir.string() + " --quiet");
  EXPECT_EQ(r.status, 2) << r.err;
  EXPECT_NE(r.err.find("would overwrite this input"), std::string::npos) << r.err;
  EXPECT_EQ(test::ReadText(s.dir / "coverage.ply"), mesh);
  // A failed run into a new folder leaves no folder behind.
  const fs::path fresh = s.dir / "fresh";
  EXPECT_EQ(RunCli(Evaluate(s, fresh, "--per-point " + s.scene.string())).status, 2);
  EXPECT_FALSE(fs::exists(fresh));
  (void)before;
}

TEST(OutputSet, ASecondRunIntoALockedFolderIsRefusedNamingThePid) {
  OutScene s(1);
  const fs::path out = s.dir / "out";
  fs::create_directories(out / ".flashcov");
  const int fd = ::open((out / ".flashcov" / "lock").c_str(), O_RDWR | O_CREAT, 0644);
  ASSERT_GE(fd, 0);
  ASSERT_EQ(::flock(fd, LOCK_EX | LOCK_NB), 0);
  const std::string pid = "4242\n";
  ASSERT_EQ(::write(fd, pid.data(), pid.size()), static_cast<ssize_t>(pid.size()));
  const auto r = RunCli(Evaluate(s, out));
  EXPECT_EQ(r.status, 2);
  EXPECT_NE(r.err.find("another flashcov run (pid 4242)"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(out / "report.json"));
  ::close(fd);
  EXPECT_EQ(RunCli(Evaluate(s, out)).status, 0);
}

// A pid that no process has: a child that has exited and been reaped.
long DeadPid() {
  const pid_t child = ::fork();
  if (child == 0) ::_exit(0);
  int status = 0;
  ::waitpid(child, &status, 0);
  return child;
}

TEST(OutputSet, WhatDeadRunsLeftIsRemovedOrTheirCommitFinished) {
  OutScene s(1);
  const fs::path out = s.dir / "out";
  ASSERT_EQ(RunCli(Evaluate(s, out)).status, 0);
  // An uncommitted staging folder and an external temporary it recorded.
  const std::string dead = std::to_string(DeadPid());
  const fs::path staging = out / (".flashcov-tmp-" + dead);
  fs::create_directories(staging);
  test::WriteText(staging / "coverage.ply", "half a file");
  const fs::path ext_tmp = s.dir / ("p.csv.flashcov-tmp-" + dead);
  test::WriteText(ext_tmp, "half a csv");
  test::WriteText(staging / "externals.txt", "\"" + ext_tmp.string() + "\"\n");
  const std::string report = test::ReadText(out / "report.json");
  ASSERT_EQ(RunCli(Evaluate(s, out)).status, 0);
  EXPECT_FALSE(fs::exists(staging));
  EXPECT_FALSE(fs::exists(ext_tmp));
  EXPECT_EQ(test::ReadText(out / "report.json"), report);

  // A run killed in its commit: its journal lists the new set; the old file is still there.
  const std::string dead2 = std::to_string(DeadPid());
  const fs::path staging2 = out / (".flashcov-tmp-" + dead2);
  fs::create_directories(staging2);
  test::WriteText(staging2 / "a.txt", "new a");
  test::WriteText(out / "a.txt", "old a");
  test::WriteText(out / "b.txt", "old b, not in the new set");
  test::WriteText(
      staging2 / "commit.json",
      "{\n  \"command\": \"test\",\n  \"scene_sha256\": \"\",\n  \"time\": \"\",\n  \"files\": [\n"
      "    \"a.txt\"\n  ],\n  \"remove\": [\n    \"b.txt\"\n  ]\n}\n");
  RecoverStaging(out, staging2);
  EXPECT_EQ(test::ReadText(out / "a.txt"), "new a");
  EXPECT_FALSE(fs::exists(out / "b.txt"));
  EXPECT_FALSE(fs::exists(staging2));
  EXPECT_NE(test::ReadText(out / ".flashcov" / "test.json").find("\"a.txt\""), std::string::npos);
}

// FLASHCOV_FAIL_AT: a run that fails before its k-th output file, its k-th rename in the
// commit, or its k-th evaluation block leaves exactly the old set, for every k; a clean
// rerun then leaves exactly the new set and no staging folder.
TEST(OutputSet, FaultInjectionAtEveryPointLeavesTheOldSet) {
  OutScene s(3);
  const fs::path out = s.dir / "out", per_point = s.dir / "points.csv";
  const std::string extra = "--gradient --per-point " + per_point.string();
  ASSERT_EQ(RunCli(Evaluate(s, out, extra)).status, 0);
  Snapshot old_set = Snap(out);
  const std::string old_csv = test::ReadText(per_point);
  s.Write(3, "city.obj", 6);  // the new run's results differ
  int failures = 0;
  for (const char* kind : {"write", "commit", "block"}) {
    for (int k = 1;; ++k) {
      const std::string env = std::string("FLASHCOV_FAIL_AT=") + kind + ":" + std::to_string(k);
      const auto r = RunCli(Evaluate(s, out, extra), env);
      if (r.status == 0) break;  // past the last point of this kind: the run went through
      ++failures;
      ASSERT_EQ(r.status, 1) << env << "\n" << r.err;
      EXPECT_NE(r.err.find("injected fault"), std::string::npos) << r.err;
      EXPECT_EQ(Diff(Snap(out), old_set), "") << env;
      EXPECT_EQ(test::ReadText(per_point), old_csv) << env;
      EXPECT_TRUE(Leftovers(s.dir).empty()) << env;
      ASSERT_LT(k, 100) << env;
    }
    // The run that went through wrote the new set; put the old one back for the next kind.
    const Snapshot new_set = Snap(out);
    EXPECT_NE(new_set.at("report.json"), old_set.at("report.json"));
    EXPECT_EQ(Visible(new_set), Visible(old_set));
    EXPECT_NE(test::ReadText(per_point), old_csv);
    EXPECT_TRUE(Leftovers(s.dir).empty());
    s.Write(3);
    ASSERT_EQ(RunCli(Evaluate(s, out, extra)).status, 0);
    EXPECT_EQ(Snap(out).at("report.json"), old_set.at("report.json"));
    old_set = Snap(out);  // the same results; run.json and the manifest's time are new
    s.Write(3, "city.obj", 6);
  }
  // 10 files (report, run, 2 PLYs, sensors.csv, heatmap, 3 sensor maps, the per-point CSV), and
  // viewer.html and viewer_data.js where the build made the viewer's page, before each of which
  // a write can fail, their renames, and 4 blocks of 1,024 task points (3,204 points).
  const int files = FindViewerPage().empty() ? 10 : 12;
  EXPECT_EQ(failures, files + files + 4);
}

// A signal that comes while a commit moves its files lets the commit finish: at each of the 10
// moves, 12 with the viewer's files (FLASHCOV_FAIL_AT=signal:K raises SIGINT there) the run ends
// with exit 0, says its outputs are complete, and leaves the whole new set and nothing staged.
TEST(OutputSet, SignalDuringTheCommitLeavesTheWholeNewSet) {
  OutScene s(3);
  const fs::path out = s.dir / "out", per_point = s.dir / "points.csv";
  const std::string extra = "--gradient --per-point " + per_point.string();
  ASSERT_EQ(RunCli(Evaluate(s, out, extra)).status, 0);
  const Snapshot old_set = Snap(out);
  s.Write(3, "city.obj", 6);  // the new run's results differ
  const fs::path reference = s.dir / "reference";
  ASSERT_EQ(RunCli(Evaluate(s, reference, "--gradient")).status, 0);
  const Snapshot new_set = Snap(reference);
  const int moves = FindViewerPage().empty() ? 10 : 12;
  for (int k = 1; k <= moves; ++k) {
    const std::string env = "FLASHCOV_FAIL_AT=signal:" + std::to_string(k);
    const auto r = RunCli(Evaluate(s, out, extra), env);
    ASSERT_EQ(r.status, 0) << env << "\n" << r.err;
    EXPECT_NE(r.err.find("outputs were committed; they are complete"), std::string::npos) << r.err;
    const Snapshot got = Snap(out);
    EXPECT_EQ(Visible(got), Visible(new_set)) << env;
    EXPECT_EQ(got.at("report.json"), new_set.at("report.json")) << env;
    EXPECT_NE(got.at("report.json"), old_set.at("report.json")) << env;
    EXPECT_TRUE(Leftovers(s.dir).empty()) << env;
  }
}

// The cancellation mechanism a front end calls: a request makes the evaluation's next
// checkpoint throw Cancelled with the signal; once cleared, the same evaluation runs through.
TEST(Cancel, ARequestStopsTheEvaluationAndAClearedOneDoesNot) {
  test::SceneFixture f;
  f.Build(test::BiSceneText("", "",
                            "  - {model: bi, position: [0, 0, 3], rotation_deg: [180, 0, 0]}\n"),
          test::WallAndBoxCity());
  const Evaluator ev = f.Eval();
  const std::vector<PlacedSensor> placed = PlaceSensors(f.scene.sensors, f.world);
  EXPECT_FALSE(CancelRequested());
  RequestCancel(SIGTERM);
  EXPECT_TRUE(CancelRequested());
  try {
    ev.Evaluate(placed, {});
    ADD_FAILURE() << "no Cancelled";
  } catch (const Cancelled& c) {
    EXPECT_EQ(c.signal(), SIGTERM);
  }
  ClearCancel();
  EXPECT_FALSE(CancelRequested());
  const Evaluation e = ev.Evaluate(placed, {});
  EXPECT_GT(e.covered_area, 0);
}

// Runs flashcov with `args`, sends `signal` after `delay`, returns the exit status (128 + n
// for a death by signal n).
int RunAndSignal(const std::vector<std::string>& args, double delay_s, int signal) {
  std::vector<char*> argv;
  std::string binary = FLASHCOV_BINARY;
  argv.push_back(binary.data());
  std::vector<std::string> copy = args;
  for (std::string& a : copy) argv.push_back(a.data());
  argv.push_back(nullptr);
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, 1, "/dev/null", O_WRONLY, 0);
  posix_spawn_file_actions_addopen(&actions, 2, "/dev/null", O_WRONLY, 0);
  pid_t pid = 0;
  EXPECT_EQ(posix_spawn(&pid, binary.c_str(), &actions, nullptr, argv.data(), environ), 0);
  posix_spawn_file_actions_destroy(&actions);
  std::this_thread::sleep_for(std::chrono::duration<double>(delay_s));
  ::kill(pid, signal);
  int status = 0;
  ::waitpid(pid, &status, 0);
  if (WIFSIGNALED(status)) return 128 + WTERMSIG(status);
  return WEXITSTATUS(status);
}

// Real signals on a 1 M-triangle city with every output: SIGINT stops the run with exit 130
// and the old set intact; after SIGKILL at any moment a rerun leaves exactly the new set.
TEST(OutputSetSignals, SigintAndSigkillDuringAOneMillionTriangleEvaluate) {
  const fs::path dir = test::TempDir("signals");
  ASSERT_EQ(RunCli("gencity --triangles 1000000 --seed 3 --sensor-count 7 --out " +
                   (dir / "city.ply").string() + " --scene " + (dir / "scene.yaml").string())
                .status,
            0);
  const fs::path out = dir / "out", csv = dir / "points.csv";
  const std::vector<std::string> args = {"evaluate",    (dir / "scene.yaml").string(),
                                         "--out",       out.string(),
                                         "--per-point", csv.string(),
                                         "--gradient",  "--heatmap-field",
                                         "k",           "--quiet"};
  std::string cmd;
  for (const std::string& a : args) cmd += a + " ";
  // The old set: the default heatmap field. The new one: field k (heatmap.png differs).
  ASSERT_EQ(RunCli("evaluate " + (dir / "scene.yaml").string() + " --out " + out.string() +
                   " --per-point " + csv.string() + " --gradient --quiet")
                .status,
            0);
  const Snapshot old_set = Snap(out);
  const std::string old_csv = test::ReadText(csv);
  const auto t0 = std::chrono::steady_clock::now();
  const fs::path reference = dir / "reference";
  ASSERT_EQ(RunCli(test::Sub(cmd, out.string(), reference.string())).status, 0);
  const double T = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  test::WriteText(csv, old_csv);  // the reference run wrote it too
  const Snapshot new_set = Snap(reference);
  auto same_as_new = [&](const Snapshot& got) {
    if (Visible(got) != Visible(new_set)) return false;
    for (const auto& [name, bytes] : new_set)
      if (name[0] != '.' && name != "run.json" && got.at(name) != bytes) return false;
    return true;
  };
  int stopped = 0;
  for (const double f : {0.15, 0.4, 0.65, 0.9}) {
    const int status = RunAndSignal(args, f * T, SIGINT);
    if (status == 130) {
      ++stopped;
      EXPECT_EQ(Diff(Snap(out), old_set), "") << "SIGINT at " << f << " T";
      EXPECT_EQ(test::ReadText(csv), old_csv);
      EXPECT_TRUE(Leftovers(dir).empty()) << "SIGINT at " << f << " T";
    } else {
      ASSERT_EQ(status, 0) << "SIGINT at " << f << " T";  // it had finished
      EXPECT_TRUE(same_as_new(Snap(out)));
      break;
    }
  }
  EXPECT_GE(stopped, 2) << "T = " << T << " s";
  for (const double f : {0.2, 0.5, 0.75, 0.95}) {
    const int status = RunAndSignal(args, f * T, SIGKILL);
    EXPECT_TRUE(status == 128 + SIGKILL || status == 0) << status;
    ASSERT_EQ(RunCli(cmd).status, 0);
    EXPECT_TRUE(same_as_new(Snap(out))) << "SIGKILL at " << f << " T";
    EXPECT_TRUE(Leftovers(dir).empty()) << "SIGKILL at " << f << " T";
  }
  fs::remove_all(dir);
}

}  // namespace
}  // namespace flashcov
