#include "reloc/io/results_csv.hpp"

#include <filesystem>
#include <fstream>
#include <iomanip>
#include <sstream>

#include "reloc/io/io_error.hpp"
#include "reloc/io/text_parse.hpp"

namespace reloc {
namespace {

constexpr const char* kHeader =
    "sequence,index,timestamp,status,x,y,z,qx,qy,qz,qw,inliers,correspondences,inlier_ratio,latency_ms";

std::string format_row(const ResultRow& r) {
  std::ostringstream s;
  s << std::setprecision(10) << r.sequence << ',' << r.index << ',' << r.timestamp << ',' << r.status << ',' << r.t.x()
    << ',' << r.t.y() << ',' << r.t.z() << ',' << r.q.x() << ',' << r.q.y() << ',' << r.q.z() << ',' << r.q.w() << ','
    << r.inliers << ',' << r.correspondences << ',' << r.inlier_ratio << ',' << r.latency_ms << '\n';
  return s.str();
}

}  // namespace

void write_results_csv(const std::string& path, const std::vector<ResultRow>& rows) {
  std::ofstream f(path, std::ios::trunc);
  if (!f) throw IoError(path, 0, "cannot write");
  f << kHeader << '\n';
  for (const auto& r : rows) f << format_row(r);
  if (!f) throw IoError(path, 0, "write failed");
}

void append_result_row(const std::string& path, const ResultRow& row) {
  std::error_code ec;
  const bool fresh = !std::filesystem::exists(path, ec) || std::filesystem::file_size(path, ec) == 0;
  std::ofstream f(path, std::ios::app);
  if (!f) throw IoError(path, 0, "cannot append");
  if (fresh) f << kHeader << '\n';
  f << format_row(row);
  f.flush();
  if (!f) throw IoError(path, 0, "write failed");
}

std::vector<ResultRow> read_results_csv(const std::string& path) {
  std::ifstream f(path);
  if (!f) throw IoError(path, 0, "cannot open file");
  std::string line;
  long lineno = 0;
  std::vector<ResultRow> rows;
  while (std::getline(f, line)) {
    ++lineno;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (lineno == 1) {
      if (line != kHeader) throw IoError(path, 1, "not a results CSV (unexpected header)");
      continue;
    }
    if (line.empty()) continue;
    const std::vector<std::string> tok = split_fields(line);
    if (tok.size() != 15) throw IoError(path, lineno, "expected 15 columns, got " + std::to_string(tok.size()));
    const auto num = [&](int k, const char* what) { return parse_double(tok[k], path, lineno, what); };
    const auto count = [&](int k, const char* what) {
      return static_cast<int>(parse_long(tok[k], path, lineno, what, 0, INT_MAX));
    };
    ResultRow r;
    r.sequence = tok[0];
    r.index = count(1, "index");
    r.timestamp = num(2, "timestamp");
    r.status = tok[3];
    r.t = {num(4, "x"), num(5, "y"), num(6, "z")};
    r.q = Eigen::Quaterniond(num(10, "qw"), num(7, "qx"), num(8, "qy"), num(9, "qz"));
    r.inliers = count(11, "inliers");
    r.correspondences = count(12, "correspondences");
    r.inlier_ratio = num(13, "inlier_ratio");
    r.latency_ms = num(14, "latency_ms");
    rows.push_back(r);
  }
  if (lineno == 0) throw IoError(path, 0, "empty file");
  return rows;
}

}  // namespace reloc
