#include "reloc/eval/column_stats.hpp"

#include <algorithm>
#include <cmath>
#include <fstream>

#include "reloc/eval/metrics.hpp"
#include "reloc/io/io_error.hpp"
#include "reloc/io/text_parse.hpp"

namespace reloc::eval {

ColumnStats column_stats(const std::vector<std::string>& paths, const std::string& column) {
  std::vector<double> values;
  ColumnStats st;
  for (const auto& path : paths) {
    std::ifstream in(path);
    std::string line;
    if (!in || !std::getline(in, line)) throw IoError(path, 1, "cannot read a header line");
    const auto header = split_fields(line, ',');
    const auto it = std::find(header.begin(), header.end(), column);
    if (it == header.end()) throw IoError(path, 1, "no column '" + column + "'");
    const auto c = static_cast<std::size_t>(it - header.begin());
    for (long lineno = 2; std::getline(in, line); ++lineno) {
      if (detail::blank(line)) continue;
      const auto cells = split_fields(line, ',');
      if (cells.size() != header.size())
        throw IoError(path, lineno,
                      std::to_string(cells.size()) + " cells, the header has " + std::to_string(header.size()));
      const double v = parse_double(cells[c], path, lineno, column.c_str());
      ++st.rows;
      if (std::isfinite(v)) values.push_back(v);
    }
  }
  st.n = values.size();
  st.mean = std::nan("");
  if (!values.empty()) {
    st.mean = 0;
    for (double v : values) st.mean += v / static_cast<double>(values.size());
  }
  st.p50 = percentile(values, 50);
  st.p90 = percentile(values, 90);
  st.p99 = percentile(values, 99);
  return st;
}

}  // namespace reloc::eval
