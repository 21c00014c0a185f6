#include "reloc/common/results_csv.hpp"

#include <filesystem>
#include <fstream>
#include <iomanip>
#include <sstream>

#include "reloc/common/io_error.hpp"

namespace reloc {
namespace {

constexpr const char* kHeader =
    "sequence,index,timestamp,status,x,y,z,qx,qy,qz,qw,inliers,correspondences,inlier_ratio,latency_ms";

std::string format_row(const ResultRow& r) {
  std::ostringstream s;
  s << std::setprecision(10) << r.sequence << ',' << r.index << ',' << r.timestamp << ',' << r.status
    << ',' << r.t.x() << ',' << r.t.y() << ',' << r.t.z() << ',' << r.q.x() << ',' << r.q.y() << ','
    << r.q.z() << ',' << r.q.w() << ',' << r.inliers << ',' << r.correspondences << ','
    << r.inlier_ratio << ',' << r.latency_ms << '\n';
  return s.str();
}

double num(const std::string& tok, const std::string& path, long line) {
  char* end = nullptr;
  const double v = std::strtod(tok.c_str(), &end);
  if (tok.empty() || *end != '\0') throw IoError(path, line, "not a number: '" + tok + "'");
  return v;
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
    std::vector<std::string> tok;
    std::stringstream ss(line);
    std::string t;
    while (std::getline(ss, t, ',')) tok.push_back(t);
    if (tok.size() != 15) throw IoError(path, lineno, "expected 15 columns, got " + std::to_string(tok.size()));
    ResultRow r;
    r.sequence = tok[0];
    r.index = static_cast<int>(num(tok[1], path, lineno));
    r.timestamp = num(tok[2], path, lineno);
    r.status = tok[3];
    r.t = {num(tok[4], path, lineno), num(tok[5], path, lineno), num(tok[6], path, lineno)};
    r.q = Eigen::Quaterniond(num(tok[10], path, lineno), num(tok[7], path, lineno),
                             num(tok[8], path, lineno), num(tok[9], path, lineno));
    r.inliers = static_cast<int>(num(tok[11], path, lineno));
    r.correspondences = static_cast<int>(num(tok[12], path, lineno));
    r.inlier_ratio = num(tok[13], path, lineno);
    r.latency_ms = num(tok[14], path, lineno);
    rows.push_back(r);
  }
  if (lineno == 0) throw IoError(path, 0, "empty file");
  return rows;
}

}  // namespace reloc
