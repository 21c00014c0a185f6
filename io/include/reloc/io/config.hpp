#pragma once
// Config structs load from JSON or YAML-free JSON files; unknown keys are rejected by name so a typo
// never silently falls back to a default.
#include <nlohmann/json.hpp>
#include <cmath>
#include <cstdint>
#include <initializer_list>
#include <limits>
#include <stdexcept>
#include <type_traits>
#include <string>

namespace reloc {

// Throws std::invalid_argument("<context>: unknown key 'x' (known: a, b, c)").
void reject_unknown_keys(const nlohmann::json& j, std::initializer_list<const char*> known, const std::string& context);
// Parses a JSON file; throws IoError with the file and line of a syntax error.
nlohmann::json load_json_file(const std::string& path);
nlohmann::json parse_json_text(const std::string& text, const std::string& name);
// Writes to path.tmp then renames, so readers never see a half-written file.
void write_file_atomic(const std::string& path, const std::string& content);

// A JSON value as text for an error message; bytes that are not UTF-8 are shown replaced (a plain
// dump() throws on them).
inline std::string json_text(const nlohmann::json& v) {
  return v.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
}

// Reads j[key] into out when present. Strict: type errors name the key, an integer field takes
// only an integer within its type's range (not 3.5, -1 for an unsigned, 1e300), a float field only
// a number its type can hold (nlohmann's own conversions would truncate or overflow silently).
template <typename T>
void get_if_present(const nlohmann::json& j, const char* key, T& out, const std::string& context) {
  auto it = j.find(key);
  if (it == j.end()) return;
  const auto refuse = [&](const std::string& why) {
    throw std::invalid_argument(context + ": key '" + key + "': " + why + " (got " + json_text(*it) + ")");
  };
  if constexpr (std::is_integral_v<T> && !std::is_same_v<T, bool>) {
    if (!it->is_number_integer()) refuse("expected an integer");
    using Limits = std::numeric_limits<T>;
    if (it->is_number_unsigned()) {
      const auto v = it->get<uint64_t>();
      if (v > static_cast<uint64_t>(Limits::max())) refuse("out of range");
      out = static_cast<T>(v);
    } else {
      const auto v = it->get<int64_t>();
      if (v < 0 ? (!Limits::is_signed || v < static_cast<int64_t>(Limits::min()))
                : static_cast<uint64_t>(v) > static_cast<uint64_t>(Limits::max()))
        refuse("out of range");
      out = static_cast<T>(v);
    }
  } else if constexpr (std::is_floating_point_v<T>) {
    if (!it->is_number()) refuse("expected a number");
    const double v = it->get<double>();
    if (!(std::abs(v) <= static_cast<double>(std::numeric_limits<T>::max()))) refuse("out of range");
    out = static_cast<T>(v);
  } else {
    try {
      out = it->get<T>();
    } catch (const nlohmann::json::exception& e) {
      throw std::invalid_argument(context + ": key '" + key + "': " + e.what());
    }
  }
}

}  // namespace reloc
