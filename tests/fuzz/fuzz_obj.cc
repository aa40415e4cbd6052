// libFuzzer target for the OBJ reader: any input either parses or throws InputError, and a
// parsed mesh only holds indices below its vertex count.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string_view>

#include "engine/world/mesh_io.h"
#include "sensors/error.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  try {
    const flashcov::RawMesh mesh =
        flashcov::ParseObj(std::string_view(reinterpret_cast<const char*>(data), size), "fuzz.obj");
    for (const std::uint32_t i : mesh.triangles) {
      if (i >= mesh.VertexCount()) std::abort();
    }
  } catch (const flashcov::InputError&) {
  }
  return 0;
}
