#pragma once
// One table per config struct lists each field once: its JSON key, its command-line flag, a help
// line and its valid range. JSON out and in, the unknown-key check, range validation, CLI options
// and --print-config all come from that table, so adding a field is one line.
//
// A struct takes part with a free function found by argument-dependent lookup, for the struct and
// its const form alike:
//   template <class Self, class Visit, FieldsOf<Self, MyConfig> = 0>
//   void visit_fields(Self& s, Visit&& v) {
//     v(Field{"epochs", "--epochs", "passes over the data"}, s.epochs, Range{1, 100000});
//   }
// A member that has its own visit_fields is a nested JSON object. A closed choice is an enum with
// an EnumNames specialisation; it is written and read as its name.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <limits>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "reloc/io/config.hpp"

namespace reloc {

struct Field {
  const char* key;  // JSON key
  const char* flag;  // command-line flag ("" = only through --set key=value); a bool flag named
      // "--no-..." sets the field to false, any other to true
  const char* help;  // one line for --help
};

// The values a number may take; the bounds are inclusive unless marked open. Non-finite values
// are never valid (JSON cannot carry them).
struct Range {
  double lo = -std::numeric_limits<double>::infinity();
  double hi = std::numeric_limits<double>::infinity();
  bool lo_open = false, hi_open = false;
};

// Enables a visit_fields template for T and const T only.
template <class Self, class T>
using FieldsOf = std::enable_if_t<std::is_same_v<std::remove_const_t<Self>, T>, int>;

// Specialise with `static constexpr std::array<std::pair<E, const char*>, N> names{{...}};`.
template <class E>
struct EnumNames;

template <class E>
const char* enum_name(E e) {
  for (const auto& [value, name] : EnumNames<E>::names)
    if (value == e) return name;
  return "?";
}

// "a, b or c": the choices as an error message names them.
template <class E>
std::string enum_choices() {
  std::string s;
  const auto& names = EnumNames<E>::names;
  for (std::size_t i = 0; i < names.size(); ++i)
    s += std::string(i == 0 ? "" : (i + 1 == names.size() ? " or " : ", ")) + names[i].second;
  return s;
}

namespace config_detail {

template <class E, class = void>
struct is_named_enum : std::false_type {};
template <class E>
struct is_named_enum<E, std::void_t<decltype(EnumNames<E>::names)>> : std::true_type {};

struct AnyVisit {
  template <class T>
  void operator()(const Field&, T&, const Range& = {}) const {}
};
template <class T, class = void>
struct has_fields : std::false_type {};
template <class T>
struct has_fields<T, std::void_t<decltype(visit_fields(std::declval<T&>(), AnyVisit{}))>> : std::true_type {};

inline std::string number_text(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%g", v);
  return buf;
}

// "must be in [1, 100000]", "must be >= 0", "must be <= 10", "must be in (0, 10]".
inline std::string range_text(const Range& r) {
  const bool has_lo = std::isfinite(r.lo), has_hi = std::isfinite(r.hi);
  if (has_lo && has_hi)
    return "must be in " + std::string(r.lo_open ? "(" : "[") + number_text(r.lo) + ", " + number_text(r.hi) +
           (r.hi_open ? ")" : "]");
  if (has_lo) return std::string("must be ") + (r.lo_open ? "> " : ">= ") + number_text(r.lo);
  if (has_hi) return std::string("must be ") + (r.hi_open ? "< " : "<= ") + number_text(r.hi);
  return "must be finite";
}

inline bool in_range(double v, const Range& r) {
  if (!std::isfinite(v)) return false;
  if (r.lo_open ? !(v > r.lo) : !(v >= r.lo)) return false;
  return r.hi_open ? v < r.hi : v <= r.hi;
}

}  // namespace config_detail

template <class T>
nlohmann::json fields_to_json(const T& s) {
  nlohmann::json j = nlohmann::json::object();
  visit_fields(s, [&j](const Field& f, const auto& m, const Range& = {}) {
    using M = std::decay_t<decltype(m)>;
    if constexpr (config_detail::has_fields<M>::value)
      j[f.key] = fields_to_json(m);
    else if constexpr (config_detail::is_named_enum<M>::value)
      j[f.key] = enum_name(m);
    else
      j[f.key] = m;
  });
  return j;
}

namespace config_detail {

template <class T>
void read_fields(const nlohmann::json& j, T& s, const std::string& context) {
  if (!j.is_object()) throw std::invalid_argument(context + ": expected a JSON object");
  std::vector<std::string> keys;
  visit_fields(s, [&](const Field& f, auto& m, const Range& = {}) {
    using M = std::decay_t<decltype(m)>;
    keys.emplace_back(f.key);
    const auto it = j.find(f.key);
    if (it == j.end()) return;
    if constexpr (has_fields<M>::value) {
      read_fields(*it, m, context + "." + f.key);
    } else if constexpr (is_named_enum<M>::value) {
      const std::string got = it->is_string() ? it->get<std::string>() : json_text(*it);
      for (const auto& [value, name] : EnumNames<M>::names)
        if (it->is_string() && got == name) {
          m = value;
          return;
        }
      throw std::invalid_argument(context + ": " + f.key + " must be " + enum_choices<M>() + " (got '" + got + "')");
    } else {
      get_if_present(j, f.key, m, context);
    }
  });
  for (auto it = j.begin(); it != j.end(); ++it)
    if (std::find(keys.begin(), keys.end(), it.key()) == keys.end()) {
      std::string known;
      for (const auto& k : keys) known += (known.empty() ? "" : ", ") + k;
      throw std::invalid_argument(context + ": unknown key '" + it.key() + "' (known: " + known + ")");
    }
}

}  // namespace config_detail

// Reads the keys j has into s and leaves the others as they are (a nested object merges over the
// nested struct). Strict: an unknown key, a wrong type, an unknown choice or a string that is not
// UTF-8 throws std::invalid_argument naming the key. Ranges are checked by fields_problem.
template <class T>
void fields_from_json(const nlohmann::json& j, T& s, const std::string& context) {
  try {
    (void)j.dump();  // every string must be UTF-8: the config is written out again as JSON
  } catch (const nlohmann::json::type_error& e) {
    throw std::invalid_argument(context + ": " + e.what());
  }
  config_detail::read_fields(j, s, context);
}

// The first field outside its range, as "stage2.epochs must be in [1, 100000]"; empty when none.
template <class T>
std::string fields_problem(const T& s, const std::string& prefix = "") {
  std::string problem;
  visit_fields(s, [&](const Field& f, const auto& m, const Range& r = {}) {
    using M = std::decay_t<decltype(m)>;
    if (!problem.empty()) return;
    if constexpr (config_detail::has_fields<M>::value)
      problem = fields_problem(m, prefix + f.key + ".");
    else if constexpr (std::is_arithmetic_v<M> && !std::is_same_v<M, bool>)
      if (!config_detail::in_range(static_cast<double>(m), r))
        problem = prefix + f.key + " " + config_detail::range_text(r);
  });
  return problem;
}

}  // namespace reloc
