// SHA-256 of a byte string, as lowercase hex (run.json "scene_sha256").
#pragma once

#include <string>
#include <string_view>

namespace flashcov {

std::string Sha256Hex(std::string_view bytes);

}  // namespace flashcov
