#include "engine/world/presets.h"

#include <dlfcn.h>
#include <unistd.h>

#include <algorithm>
#include <cstdlib>
#include <map>
#include <set>
#include <system_error>

#include "engine/world/scene_yaml.h"

namespace flashcov {
namespace fs = std::filesystem;
using namespace scene_yaml;  // NOLINT: the parser's helpers

namespace {

// The running executable's folder (Linux: /proc/self/exe), empty when unknown.
fs::path ExecutableFolder() {
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  return ec ? fs::path() : exe.parent_path();
}

// The folder of the binary holding this code: the executable, or libflashcov.so in a program
// that links the library (Linux: dladdr), empty when unknown.
fs::path CodeFolder() {
  Dl_info info;
  if (dladdr(reinterpret_cast<void*>(&ExecutableFolder), &info) == 0 || !info.dli_fname) return {};
  std::error_code ec;
  const fs::path file = fs::canonical(info.dli_fname, ec);
  return ec ? fs::path() : file.parent_path();
}

void AddFolder(std::vector<fs::path>& out, const fs::path& dir) {
  std::error_code ec;
  if (dir.empty() || !fs::is_directory(dir, ec)) return;
  const fs::path canonical = fs::weakly_canonical(dir, ec);
  const fs::path key = ec ? dir : canonical;
  if (std::find(out.begin(), out.end(), key) == out.end()) out.push_back(key);
}

std::vector<PresetSource> ParseSources(const Cursor& c) {
  std::vector<Cursor> entries;
  if (c.IsSequence()) {
    if (c.size() == 0) c.Fail("expected a {document, url, date} mapping or a non-empty list");
    for (std::size_t i = 0; i < c.size(); ++i) entries.push_back(c.At(i));
  } else {
    entries.push_back(c);
  }
  std::vector<PresetSource> out;
  for (const Cursor& e : entries) {
    e.AllowOnly({"document", "url", "date"});
    PresetSource s;
    s.document = e.Required("document").Name();
    s.url = e.Required("url").Name();
    s.date = e.Required("date").Name();
    out.push_back(std::move(s));
  }
  return out;
}

}  // namespace

std::vector<fs::path> ShareFolders(const std::string& name) {
  std::vector<fs::path> out;
  for (const fs::path& bin : {ExecutableFolder(), CodeFolder()})
    if (!bin.empty()) AddFolder(out, bin.parent_path() / "share" / "flashcov" / name);
  return out;
}

std::vector<fs::path> PresetDirectories() {
  std::vector<fs::path> out;
  if (const char* env = std::getenv("FLASHCOV_SENSORS_DIR"); env && *env) AddFolder(out, env);
  for (const fs::path& dir : ShareFolders("sensors")) AddFolder(out, dir);
#ifdef FLASHCOV_BUILD_SENSORS_DIR
  AddFolder(out, FLASHCOV_BUILD_SENSORS_DIR);
#endif
#ifdef FLASHCOV_INSTALL_SENSORS_DIR
  AddFolder(out, FLASHCOV_INSTALL_SENSORS_DIR);
#endif
  return out;
}

bool IsPresetPath(std::string_view value) {
  return value.find('/') != std::string_view::npos ||
         (value.size() >= 5 && value.substr(value.size() - 5) == ".yaml");
}

fs::path FindPresetFile(const std::string& id) {
  for (const fs::path& dir : PresetDirectories()) {
    std::error_code ec;
    const fs::path f = dir / (id + ".yaml");
    if (fs::is_regular_file(f, ec)) return f;
  }
  return {};
}

Preset LoadPreset(const fs::path& file) {
  const std::string name = file.string();
  const std::string text = ReadYamlFile(file, "preset");
  try {
    const YAML::Node root = LoadYaml(text, name);
    const Cursor top(name, root, "");
    if (!root.IsMap()) throw InputError(name, "", "expected a mapping of model keys");
    std::vector<const char*> allowed(kModelKeys.begin(), kModelKeys.end());
    for (const char* k : {"name", "source", "assumptions"}) allowed.push_back(k);
    top.AllowOnly(allowed);

    Preset p;
    p.file = file;
    p.id = file.stem().string();
    p.name = top.Required("name").Name();
    p.sources = ParseSources(top.Required("source"));
    YAML::Node model(YAML::NodeType::Map);
    for (const auto& kv : root) {
      const std::string k = kv.first.as<std::string>();
      if (k == "name" || k == "source" || k == "assumptions") continue;
      model[k] = kv.second;
      p.keys.push_back(k);
    }
    p.model = ParseModel(Cursor(name, model, ""), p.id);
    if (top.Has("assumptions")) {
      const Cursor a = top.Get("assumptions");
      for (const auto& [key, reason] : a.NamedEntries()) {
        if (std::find(p.keys.begin(), p.keys.end(), key) == p.keys.end())
          reason.Fail("an assumption about " + Quote(key) + ", which the preset does not set");
        p.assumptions.emplace_back(key, reason.Name());
      }
    }
    return p;
  } catch (const YAML::Exception& e) {
    throw InputError(name, "line " + std::to_string(e.mark.line + 1),
                     "unexpected YAML structure: " + e.msg);
  }
}

std::vector<Preset> ListPresets() {
  std::map<std::string, fs::path> files;
  for (const fs::path& dir : PresetDirectories()) {
    std::error_code ec;
    for (const auto& entry : fs::directory_iterator(dir, ec)) {
      if (!entry.is_regular_file(ec) || entry.path().extension() != ".yaml") continue;
      files.emplace(entry.path().stem().string(), entry.path());  // the first folder wins
    }
  }
  std::vector<Preset> out;
  for (const auto& [id, file] : files) out.push_back(LoadPreset(file));
  return out;
}

std::string PresetIdList() {
  std::set<std::string> ids;
  for (const fs::path& dir : PresetDirectories()) {
    std::error_code ec;
    for (const auto& entry : fs::directory_iterator(dir, ec))
      if (entry.path().extension() == ".yaml") ids.insert(entry.path().stem().string());
  }
  std::string s;
  for (const std::string& id : ids) s += (s.empty() ? "" : ", ") + id;
  return s.empty() ? std::string("none installed") : s;
}

}  // namespace flashcov
