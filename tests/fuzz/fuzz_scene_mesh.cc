// libFuzzer target for a scene with its mesh: the bytes up to the first NUL are the scene YAML,
// the rest a small OBJ (ParseObj from memory). The scene is parsed without looking for mesh
// files, then BuildWorld makes the world and its task points (max_edge, relevance, the 1e7 m
// guards, the memory estimate). Any outcome but success or InputError aborts.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string>
#include <string_view>

#include "engine/base/limits.h"
#include "engine/world/mesh_io.h"
#include "engine/world/scene.h"
#include "engine/world/task_points.h"
#include "sensors/error.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string_view bytes(reinterpret_cast<const char*>(data), size);
  const std::size_t split = bytes.find('\0');
  const std::string yaml(bytes.substr(0, split));
  const std::string_view obj = split == std::string_view::npos ? "" : bytes.substr(split + 1);
  // Task points are bounded by memory: 64 MiB keeps a run fast and within -rss_limit_mb.
  flashcov::SetMemoryBudget(64.0 * (1 << 20));
  try {
    flashcov::SceneLoadOptions o;
    o.allow_no_sensors = true;
    const flashcov::Scene scene =
        flashcov::ParseScene(yaml, "fuzz.yaml", ".", o, /*check_mesh_files=*/false);
    std::vector<flashcov::RawMesh> meshes;
    meshes.push_back(flashcov::ParseObj(obj, "fuzz.obj"));
    const flashcov::World w = flashcov::BuildWorld(scene, std::move(meshes), {"fuzz.obj"});
    if (w.points.size() == 0 || w.points.order.size() != w.points.size()) std::abort();
    for (std::size_t i = 0; i < w.points.size(); ++i)
      if (!(w.points.area[i] > 0) || !w.points.Centroid(i).allFinite()) std::abort();
  } catch (const flashcov::InputError&) {
  }
  return 0;
}
