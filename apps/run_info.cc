#include "apps/run_info.h"

#include <tbb/global_control.h>

#include <fstream>
#include <sstream>

#include "engine/base/json.h"
#include "engine/base/sha256.h"

#ifndef FLASHCOV_VERSION
#define FLASHCOV_VERSION "0.1.0"
#endif

namespace flashcov::cli {

std::string RunJson(const Args& args, const std::string& scene_file, const Scene& scene,
                    const RunTimings& t) {
  JsonWriter w;
  w.BeginObject();
  w.Key("version").String(FLASHCOV_VERSION);
  w.Key("command").String(args.command_line());
  w.Key("scene").String(scene_file);
  w.Key("scene_sha256").String(FileSha256(scene_file));
  w.Key("threads").Int(static_cast<long long>(
      tbb::global_control::active_value(tbb::global_control::max_allowed_parallelism)));
  w.Key("timings_s").BeginObject();
  w.Key("load").Number(t.load);
  w.Key("bvh").Number(t.bvh);
  w.Key("evaluate").Number(t.evaluate);
  w.Key("gradient").Number(t.gradient);
  w.Key("write").Number(t.write);
  w.Key("images").Number(t.images);
  w.Key("outputs").BeginObject();
  for (const auto& [name, seconds] : t.outputs) w.Key(name).Number(seconds);
  w.EndObject();
  w.EndObject();
  if (!t.mpi.empty()) w.Key("mpi").Raw(t.mpi);
  w.Key("resolved").Raw(ResolvedSceneJson(scene));
  w.EndObject();
  return w.str();
}

}  // namespace flashcov::cli
