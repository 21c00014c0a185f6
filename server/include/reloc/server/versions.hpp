#pragma once
// Model versions in order, for refusing rollbacks. Two versions of one form (the same text between
// their runs of digits) compare number by number: "random-seed-10" after "random-seed-9", the
// trainer's UTC stamps ("20261218T225600Z") by time. Versions of different forms (an untrained
// "random-seed-1" and a trainer's stamp) have no order.
#include <cctype>
#include <optional>
#include <string>

namespace reloc::server {

// < 0, 0, > 0 as a is older than, the same as, newer than b; nullopt when their forms differ.
inline std::optional<int> compare_versions(const std::string& a, const std::string& b) {
  auto digit = [](char c) { return std::isdigit(static_cast<unsigned char>(c)) != 0; };
  int order = 0;  // the first difference in the numbers decides
  std::size_t i = 0, j = 0;
  while (i < a.size() && j < b.size()) {
    if (digit(a[i]) != digit(b[j])) return std::nullopt;
    if (!digit(a[i])) {
      if (a[i] != b[j]) return std::nullopt;
      ++i;
      ++j;
      continue;
    }
    while (i < a.size() && a[i] == '0') ++i;  // leading zeros do not make a number larger
    while (j < b.size() && b[j] == '0') ++j;
    std::size_t ei = i, ej = j;
    while (ei < a.size() && digit(a[ei])) ++ei;
    while (ej < b.size() && digit(b[ej])) ++ej;
    if (order == 0) {
      if (ei - i != ej - j)
        order = ei - i < ej - j ? -1 : 1;  // more digits: larger
      else if (int c = a.compare(i, ei - i, b, j, ej - j); c != 0)
        order = c < 0 ? -1 : 1;
    }
    i = ei;
    j = ej;
  }
  if (i != a.size() || j != b.size()) return std::nullopt;
  return order;
}

}  // namespace reloc::server
