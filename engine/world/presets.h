// Sensor presets (data/sensors/README.md): real products' models from their datasheets, which a
// scene names instead of typing the values in (`models: {front: {preset: hesai_ft120}}`, any
// model key given beside `preset` replaces the preset's).
//
// A preset file holds the model keys of apps/README.md, the product's `name`, its `source`
// ({document, url, date}, or a list of them) and `assumptions` ({model key: reason}) for each
// value no document gives. Built-in presets are found by id (the file's stem) in the folders of
// PresetDirectories; a value containing '/' or ending in ".yaml" is a file path relative to the
// scene file instead.
#pragma once

#include <filesystem>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "sensors/model.h"

namespace flashcov {

struct PresetSource {
  std::string document, url, date;
};

struct Preset {
  std::string id;  // the file's stem
  std::filesystem::path file;
  std::string name;               // the product, e.g. "Hesai FT120"
  SensorModel model;              // the file's model keys alone (model.name = id)
  std::vector<std::string> keys;  // the model keys the file sets, in file order
  std::vector<PresetSource> sources;
  std::vector<std::pair<std::string, std::string>> assumptions;  // model key, reason
};

// The folders searched for a preset id, in order (the first holding ID.yaml wins):
// $FLASHCOV_SENSORS_DIR when set; share/flashcov/sensors above the running executable's folder
// (an installed bin/flashcov, and build/apps/flashcov in the build tree, whose build copies
// data/sensors/ there) and above libflashcov's (an installed lib/libflashcov.so in another
// program); the build tree's and the install prefix's own folders. Only folders that exist
// are listed.
std::vector<std::filesystem::path> PresetDirectories();

// The existing folders share/flashcov/`name` above the executable's folder and above
// libflashcov's (as PresetDirectories looks for `sensors`), in that order.
std::vector<std::filesystem::path> ShareFolders(const std::string& name);

// True when a `preset:` value names a file rather than an id.
bool IsPresetPath(std::string_view value);

// The file of preset `id` in PresetDirectories, or an empty path.
std::filesystem::path FindPresetFile(const std::string& id);

// Reads and checks a preset file: InputError(file, key, reason) for an unknown key, a bad
// value, a missing source, an assumption about a key the file does not set.
Preset LoadPreset(const std::filesystem::path& file);

// Every preset of PresetDirectories (an id found twice: the first folder's), sorted by id.
std::vector<Preset> ListPresets();

// "benewake_ce30d, continental_hfl110, ...": the known ids, for messages.
std::string PresetIdList();

}  // namespace flashcov
