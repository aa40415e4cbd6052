// libFuzzer target for the scene validation on top of yaml-cpp: any text either parses into a
// scene whose models validate, or throws InputError (never another exception, never a crash).
// yaml-cpp itself is not instrumented (Debian's build); this fuzzes flashcov's own checks.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string>

#include "engine/world/scene.h"
#include "sensors/error.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    flashcov::SceneLoadOptions o;
    o.allow_no_sensors = (size % 2) == 0;
    const flashcov::Scene s =
        flashcov::ParseScene(text, "fuzz.yaml", ".", o, /*check_mesh_files=*/false);
    for (const auto& r : s.ranges)
      if (!(r.z_min < r.z_max)) std::abort();  // validation must have caught it
    for (const auto& sensor : s.sensors)
      if (sensor.model_index < 0 || sensor.model_index >= static_cast<int>(s.models.size()))
        std::abort();
  } catch (const flashcov::InputError&) {
  }
  return 0;
}
