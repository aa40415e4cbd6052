// Hostile numbers at the command line: every numeric option of every command at 0, negative,
// ±1e300, ±inf, nan, a denormal, beyond int and int64, empty and not a number. Each is exit 2
// with one line naming the option, or one of the listed values the option accepts (exit 0).
// Nothing is written by a refused run.
#include <gtest/gtest.h>

#include <set>

#include "test_util.h"

namespace flashcov {
namespace {
namespace fs = std::filesystem;

struct Option {
  std::string command;             // the command line before the value; DIR is the temp folder
  std::string name;                // the option, which the error must name
  std::set<std::string> accepted;  // values with exit 0 (each a documented, correct result)
};

// A scene of one downward sensor 3 m above a square ground of half-side `half` (n × n
// cells): dir/s.yaml over dir/ground.obj, with `tail` appended and `scene_extra` scene keys.
void WriteGroundScene(const fs::path& dir, double half, int n, const std::string& tail,
                      const std::string& scene_extra = "") {
  RawMesh m;
  test::AddGrid(m, -half, -half, half, half, 0, n);
  test::WriteText(dir / "ground.obj", test::ObjText(m));
  test::WriteText(dir / "s.yaml", "scene:\n  mesh: ground.obj\n" + scene_extra + R"(models:
  wide:
    receiver_fov_deg: [90, 60]
    pixels: [16, 8]
    pulse_width_ns: 10
    nominal_range: 15
application:
  acceptable_view_angle_deg: 70
sensors:
  - {model: wide, position: [0, 0, 3], rotation_deg: [180, 0, 0]}
)" + tail);
}

TEST(HostileCli, EveryNumericOptionAtEveryExtreme) {
  const fs::path dir = test::TempDir("hostile_cli");
  WriteGroundScene(dir, 2, 4, "optimize: {duration: 0.2}\noutput:\n  heatmap: {resolution: 0.1}\n");
  const std::string s = (dir / "s.yaml").string(), out = (dir / "out").string();
  const std::string city = " --out " + (dir / "c.ply").string();
  const std::vector<Option> options = {
      {"evaluate " + s + " --out " + out + " --threads", "--threads", {}},
      {"model " + s + " --depth", "--depth", {"4.9e-324"}},  // R_h, R_v of a denormal depth
      {"optimize " + s + " --out " + out + " --duration",
       "--duration",
       {"0", "4.9e-324"}},  // 0 steps
      {"depth " + s + " --out " + out + " --sensor", "--sensor", {"0"}},
      {"bench " + s + " --repeat", "--repeat", {}},
      {"bench " + s + " --optimizer-steps", "--optimizer-steps", {}},
      {"gencity" + city + " --seed 1 --triangles", "--triangles", {}},
      {"gencity" + city + " --triangles 1000 --seed", "--seed", {"0", "2147483648"}},
      {"gencity" + city + " --seed 1 --triangles 1000 --scene " + (dir / "g.yaml").string() +
           " --sensor-count",
       "--sensor-count",
       {}},
      // A cell of any size from 0.1 m up: beyond the mesh's box it is one cell.
      {"gencity" + city + " --ground-for " + (dir / "ground.obj").string() + " --ground-cell",
       "--ground-cell",
       {"1e300", "1e20", "2147483648", "9223372036854775808"}},
      {"validate " + s + " --memory-limit", "--memory-limit", {}},
  };
  const std::vector<std::string> values = {"0",
                                           "-1",
                                           "1e300",
                                           "-1e300",
                                           "inf",
                                           "-inf",
                                           "nan",
                                           "4.9e-324",
                                           "1e20",
                                           "2147483648",
                                           "9223372036854775808",
                                           "-9223372036854775809",
                                           "''",
                                           "abc",
                                           "1x",
                                           "0x10"};
  int cases = 0;
  for (const Option& o : options) {
    for (const std::string& v : values) {
      ++cases;
      fs::remove_all(out);
      const auto r = test::RunCli(o.command + " " + v + " --quiet");
      const std::string what = o.command + " " + v;
      if (o.accepted.count(v)) {
        EXPECT_EQ(r.status, 0) << what << "\n" << r.err;
        continue;
      }
      EXPECT_EQ(r.status, 2) << what << "\n" << r.err;
      EXPECT_EQ(test::CountLines(r.err), 1) << what << "\n" << r.err;
      EXPECT_NE(r.err.find(o.name), std::string::npos) << what << "\n" << r.err;
      EXPECT_FALSE(fs::exists(out)) << what;
    }
  }
  EXPECT_EQ(cases, 11 * 16);
  fs::remove_all(dir);
}

// Out of memory is exit 1 with one line naming the step and the size asked: here the budget
// is raised past what the process may map (ulimit -v), so the estimate lets the run start and
// an allocation fails.
TEST(HostileCli, OutOfMemoryNamesTheStepAndTheSize) {
#if defined(__has_feature)
#if __has_feature(address_sanitizer)
  GTEST_SKIP() << "AddressSanitizer's shadow memory does not start under ulimit -v";
#endif
#endif
  const fs::path dir = test::TempDir("hostile_oom");
  WriteGroundScene(dir, 10, 1, "", "  max_edge: 0.02\n");
  const auto r = test::RunCli("validate " + (dir / "s.yaml").string() + " --memory-limit 100",
                              "ulimit -v 1500000;");
  EXPECT_EQ(r.status, 1) << r.err;
  EXPECT_EQ(test::CountLines(r.err), 1) << r.err;
  EXPECT_NE(r.err.find("out of memory while loading the scene"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("an allocation of"), std::string::npos) << r.err;
  fs::remove_all(dir);
}

}  // namespace
}  // namespace flashcov
