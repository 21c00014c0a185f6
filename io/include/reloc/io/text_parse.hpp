#pragma once
// The one strict number parser of every text reader (datasets, PCD/PLY headers, results and
// correspondence CSVs, training logs): a token is a number only when all of it is, in range, and
// errors name file:line and what was expected.
#include <cerrno>
#include <climits>
#include <cstdlib>
#include <sstream>
#include <string>
#include <vector>

#include "reloc/io/io_error.hpp"

namespace reloc {

// strtod's syntax (so "nan" and "inf" too); the whole token, no overflow.
inline double parse_double(const std::string& tok, const std::string& path, long line, const char* what) {
  const char* b = tok.c_str();
  char* e = nullptr;
  errno = 0;
  const double v = std::strtod(b, &e);
  if (tok.empty() || e == b || *e != '\0' || errno == ERANGE)
    throw IoError(path, line, std::string("bad number for ") + what + ": '" + tok + "'");
  return v;
}

// A base-10 integer in [lo, hi], the whole token.
inline long parse_long(const std::string& tok, const std::string& path, long line, const char* what, long lo = LONG_MIN,
                       long hi = LONG_MAX) {
  const char* b = tok.c_str();
  char* e = nullptr;
  errno = 0;
  const long v = std::strtol(b, &e, 10);
  if (tok.empty() || e == b || *e != '\0' || errno == ERANGE || v < lo || v > hi)
    throw IoError(path, line, std::string("bad integer for ") + what + ": '" + tok + "'");
  return v;
}

// Fields of one line of our own unquoted CSVs (names never contain the separator: writers reject
// them); a trailing '\r' is dropped.
inline std::vector<std::string> split_fields(const std::string& line, char sep = ',') {
  std::vector<std::string> out;
  std::string cur;
  for (char c : line) {
    if (c == sep) {
      out.push_back(cur);
      cur.clear();
    } else if (c != '\r') {
      cur += c;
    }
  }
  out.push_back(cur);
  return out;
}

namespace detail {

// A line of numbers separated by whitespace (sep ' ') or by `sep` (blanks around a field allowed).
inline std::vector<double> parse_numbers(const std::string& line, const std::string& path, long lineno,
                                         char sep = ' ') {
  std::vector<double> v;
  std::string tok;
  std::istringstream ss(line);
  while (sep == ' ' ? static_cast<bool>(ss >> tok) : static_cast<bool>(std::getline(ss, tok, sep))) {
    while (!tok.empty() && (tok.back() == '\r' || tok.back() == ' ')) tok.pop_back();
    while (!tok.empty() && tok.front() == ' ') tok.erase(tok.begin());
    v.push_back(parse_double(tok, path, lineno, "a value"));
  }
  return v;
}

inline bool blank(const std::string& line) { return line.find_first_not_of(" \t\r") == std::string::npos; }

}  // namespace detail
}  // namespace reloc
