#pragma once
// The eval readers parse with the project's one strict parser (reloc/io/text_parse.hpp).
#include <string>
#include <vector>

#include "reloc/io/text_parse.hpp"

namespace reloc::eval::detail {

inline std::vector<std::string> split_csv(const std::string& line) { return split_fields(line, ','); }

inline int parse_int(const std::string& s, const std::string& file, long line, const char* what) {
  return static_cast<int>(parse_long(s, file, line, what, -2147483647L, 2147483647L));
}

}  // namespace reloc::eval::detail
