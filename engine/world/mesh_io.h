// Mesh files into flat double-precision arrays (sensors/README.md, "Task points").
//
// OBJ and PLY (ascii, binary little- and big-endian) are read by flashcov's own reader in
// double precision, because Debian's assimp is single precision and rounds vertices at
// city coordinates (y ≈ 447 km) to centimetres before anyone can re-centre them. Every other
// format goes through assimp with triangulation only (no post-processing that drops
// degenerate faces: sensors/README.md counts those itself).
//
// Errors are InputError(file, element or line, reason): a missing, empty, truncated or
// garbage file, a face index out of range, a mesh with zero triangles.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

namespace flashcov {

struct RawMesh {
  std::vector<double> positions;         // x, y, z per vertex, file coordinates and units
  std::vector<std::uint32_t> triangles;  // 3 vertex indices per triangle, all < vertex count
  std::size_t VertexCount() const { return positions.size() / 3; }
  std::size_t TriangleCount() const { return triangles.size() / 3; }
};

// Dispatches on the extension (case-insensitive): .obj, .ply, anything else via assimp.
RawMesh ReadMeshFile(const std::filesystem::path& path);

// The project's own parsers, on bytes in memory; `file` names the source in errors.
// Polygons are fan-triangulated; OBJ negative (relative) indices are supported.
RawMesh ParseObj(std::string_view text, const std::string& file);
RawMesh ParsePly(std::string_view bytes, const std::string& file);

// Writes a binary little-endian PLY with double vertices and int faces (used by gencity).
void WritePlyBinary(const std::filesystem::path& path, const RawMesh& mesh);

}  // namespace flashcov
