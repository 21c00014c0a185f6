#pragma once
// Minimal CSV helpers for our own unquoted formats (names never contain commas: writers reject them).
#include <cerrno>
#include <cstdlib>
#include <string>
#include <vector>

#include "reloc/common/io_error.hpp"

namespace reloc::eval::detail {

inline std::vector<std::string> split_csv(const std::string& line) {
  std::vector<std::string> out;
  std::string cur;
  for (char c : line) {
    if (c == ',') {
      out.push_back(cur);
      cur.clear();
    } else if (c != '\r') {
      cur += c;
    }
  }
  out.push_back(cur);
  return out;
}

inline double parse_double(const std::string& s, const std::string& file, long line,
                           const char* what) {
  const char* b = s.c_str();
  char* e = nullptr;
  errno = 0;
  const double v = std::strtod(b, &e);
  if (s.empty() || e == b || *e != '\0' || errno == ERANGE)
    throw IoError(file, line, std::string("bad number for ") + what + ": '" + s + "'");
  return v;
}

inline int parse_int(const std::string& s, const std::string& file, long line, const char* what) {
  const char* b = s.c_str();
  char* e = nullptr;
  errno = 0;
  const long v = std::strtol(b, &e, 10);
  if (s.empty() || e == b || *e != '\0' || errno == ERANGE || v < -2147483647L || v > 2147483647L)
    throw IoError(file, line, std::string("bad integer for ") + what + ": '" + s + "'");
  return int(v);
}

}  // namespace reloc::eval::detail
