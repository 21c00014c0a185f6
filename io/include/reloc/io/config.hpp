#pragma once
// Config structs load from JSON or YAML-free JSON files; unknown keys are rejected by name so a typo
// never silently falls back to a default.
#include <nlohmann/json.hpp>
#include <initializer_list>
#include <string>

namespace reloc {

// Throws std::invalid_argument("<context>: unknown key 'x' (known: a, b, c)").
void reject_unknown_keys(const nlohmann::json& j, std::initializer_list<const char*> known, const std::string& context);
// Parses a JSON file; throws IoError with the file and line of a syntax error.
nlohmann::json load_json_file(const std::string& path);
nlohmann::json parse_json_text(const std::string& text, const std::string& name);
// Writes to path.tmp then renames, so readers never see a half-written file.
void write_file_atomic(const std::string& path, const std::string& content);

// Reads j[key] into out when present (type errors name the key).
template <typename T>
void get_if_present(const nlohmann::json& j, const char* key, T& out, const std::string& context) {
  auto it = j.find(key);
  if (it == j.end()) return;
  try {
    out = it->get<T>();
  } catch (const nlohmann::json::exception& e) {
    throw std::invalid_argument(context + ": key '" + key + "': " + e.what());
  }
}

}  // namespace reloc
