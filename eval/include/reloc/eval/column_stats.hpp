#pragma once
// Statistics of one numeric column of CSV files with a header line (results CSVs, timings, track
// CSVs): what the bench drivers report, read with the project's strict parser instead of awk.
#include <cstddef>
#include <string>
#include <vector>

namespace reloc::eval {

struct ColumnStats {
  std::size_t rows = 0;  // data rows read
  std::size_t n = 0;  // finite values among them (nan cells: a row without the value)
  double mean = 0, p50 = 0, p90 = 0, p99 = 0;  // over the finite values; nan when n = 0
};

// Throws reloc::IoError (file:line) on a cell that is not a number or nan, a row with another
// cell count than the header, or a file without the column.
ColumnStats column_stats(const std::vector<std::string>& paths, const std::string& column);

}  // namespace reloc::eval
