#pragma once
// Shared by the text readers: split a line into numbers, naming file:line on anything else.
#include <cstdlib>
#include <sstream>
#include <string>
#include <vector>

#include "reloc/common/io_error.hpp"

namespace reloc::detail {

inline std::vector<double> parse_numbers(const std::string& line, const std::string& path,
                                         long lineno, char sep = ' ') {
  std::vector<double> v;
  std::string tok;
  std::istringstream ss(line);
  while (sep == ' ' ? static_cast<bool>(ss >> tok) : static_cast<bool>(std::getline(ss, tok, sep))) {
    while (!tok.empty() && (tok.back() == '\r' || tok.back() == ' ')) tok.pop_back();
    while (!tok.empty() && tok.front() == ' ') tok.erase(tok.begin());
    char* end = nullptr;
    const double x = std::strtod(tok.c_str(), &end);
    if (tok.empty() || end == tok.c_str() || *end != '\0')
      throw IoError(path, lineno, "not a number: '" + tok + "'");
    v.push_back(x);
  }
  return v;
}

inline bool blank(const std::string& line) {
  return line.find_first_not_of(" \t\r") == std::string::npos;
}

}  // namespace reloc::detail
