#include "engine/coverage/session.h"

#include <chrono>

namespace flashcov {

double SecondsSince(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

// The BVH of the session's world, when the options need rays.
void BuildRays(Session& s, const SessionOptions& options) {
  if (!options.need_rays) return;
  const auto t0 = std::chrono::steady_clock::now();
  if (options.on_stage) options.on_stage("BVH");
  RaySceneOptions ro;
  ro.threads = options.threads;
  s.rays = std::make_unique<RayScene>(s.world.vertices_f.data(), s.world.vertices.size() / 3,
                                      s.world.triangles.data(), s.world.TriangleCount(), ro);
  s.bvh_s = SecondsSince(t0);
}

std::unique_ptr<Session> OpenSession(Scene scene, const SessionOptions& options) {
  auto s = std::make_unique<Session>();
  s->scene = std::move(scene);
  const auto t0 = std::chrono::steady_clock::now();
  if (options.on_stage) options.on_stage("load");
  s->world = options.part ? LoadWorldPart(s->scene, kSumBlockSize, options.part_share, options.part)
                          : LoadWorld(s->scene);
  s->load_s = SecondsSince(t0);
  BuildRays(*s, options);
  return s;
}

std::unique_ptr<Session> OpenSession(Scene scene, std::vector<RawMesh> meshes,
                                     const std::vector<std::string>& names,
                                     const SessionOptions& options) {
  auto s = std::make_unique<Session>();
  s->scene = std::move(scene);
  const auto t0 = std::chrono::steady_clock::now();
  if (options.on_stage) options.on_stage("load");
  s->world = BuildWorld(s->scene, std::move(meshes), names);
  s->load_s = SecondsSince(t0);
  BuildRays(*s, options);
  return s;
}

std::unique_ptr<Session> OpenSession(const std::filesystem::path& scene_file,
                                     const SessionOptions& options) {
  auto t0 = std::chrono::steady_clock::now();
  Scene scene = LoadScene(scene_file, options.load);
  const double parse_s = SecondsSince(t0);
  auto s = OpenSession(std::move(scene), options);
  s->load_s += parse_s;
  return s;
}

}  // namespace flashcov
