// A scene ready to evaluate: parsed scene, world (meshes, task points) and the ray scene,
// with the time each stage took. Shared by every subcommand that evaluates coverage.
#pragma once

#include <chrono>
#include <filesystem>
#include <functional>
#include <memory>

#include "engine/coverage/evaluator.h"
#include "engine/world/scene.h"
#include "engine/world/task_points.h"
#include "occlusion/occlusion.h"

namespace flashcov {

struct Session {
  Scene scene;
  World world;
  std::unique_ptr<RayScene> rays;  // null when occlusion is off and no image needs rays
  double load_s = 0;
  double bvh_s = 0;
  // Under mpirun, this process's share of every evaluation (apps/README.md, "mpirun").
  const BlockPartition* partition = nullptr;
  // Under mpirun with a world held in parts (World::part), the other processes holding theirs.
  const Peers* parts = nullptr;

  Evaluator MakeEvaluator() const { return Evaluator(scene, world, rays.get(), partition, parts); }
};

struct SessionOptions {
  SceneLoadOptions load;
  bool need_rays = true;  // build the BVH (occlusion, images, depth)
  int threads = 0;
  // Called as each stage starts: "load" (the scene file and its meshes), then "BVH".
  std::function<void(const char* stage)> on_stage;
  // When set, the session holds a part of the world (LoadWorldPart, blocks of kSumBlockSize
  // points): under mpirun, a rank's share (engine/README.md, "Across processes"), about
  // `part_share` of the task points.
  ChoosePart part;
  double part_share = 1.0;
};

// Loads the scene file, its meshes and builds the BVH. Throws InputError on bad input.
std::unique_ptr<Session> OpenSession(const std::filesystem::path& scene_file,
                                     const SessionOptions& options);
// The same from a parsed scene (tests).
std::unique_ptr<Session> OpenSession(Scene scene, const SessionOptions& options);
// The same from a parsed scene and its meshes already in memory (a library front end's arrays);
// `names` label the meshes in errors.
std::unique_ptr<Session> OpenSession(Scene scene, std::vector<RawMesh> meshes,
                                     const std::vector<std::string>& names,
                                     const SessionOptions& options);

// Builds the session's BVH (and times it) when `options.need_rays`: OpenSession's last stage, for
// a caller that opened the session without it (under mpirun, a rank that casts no ray skips it).
void BuildRays(Session& s, const SessionOptions& options);

double SecondsSince(std::chrono::steady_clock::time_point t0);

}  // namespace flashcov
