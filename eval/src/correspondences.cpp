#include "reloc/eval/correspondences.hpp"

#include <cstdio>
#include <stdexcept>

#include "csv_util.hpp"
#include "reloc/io/io_error.hpp"

namespace reloc::eval {

CorrespondenceCsvWriter::CorrespondenceCsvWriter(const std::string& path, bool append) : path_(path) {
  bool need_header = true;
  if (append) {
    std::ifstream probe(path, std::ios::binary | std::ios::ate);
    need_header = !probe || probe.tellg() <= 0;
  }
  out_.open(path, append ? std::ios::app : std::ios::trunc);
  if (!out_) throw std::runtime_error(path + ": cannot open for writing");
  if (need_header) out_ << kCorrespondenceCsvHeader << '\n';
}

void CorrespondenceCsvWriter::write(const CorrespondenceRecord& r) {
  if (r.sequence.find_first_of(",\n\r") != std::string::npos)
    throw std::invalid_argument("correspondence record: sequence name '" + r.sequence +
                                "' contains a comma or newline");
  if (!r.cell.allFinite() || !r.pred.allFinite())
    throw std::invalid_argument("correspondence record: non-finite coordinate in " + r.sequence + " #" +
                                std::to_string(r.index));
  char buf[256];
  // %.9g keeps float32 inputs exact and millimetres at kilometre scale.
  std::snprintf(buf, sizeof(buf), ",%d,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%d\n", r.index, r.cell.x(), r.cell.y(), r.cell.z(),
                r.pred.x(), r.pred.y(), r.pred.z(), r.inlier ? 1 : 0);
  out_ << r.sequence << buf;
  if (!out_) throw std::runtime_error(path_ + ": write failed");
}

void CorrespondenceCsvWriter::write(const std::vector<CorrespondenceRecord>& rs) {
  for (const auto& r : rs) write(r);
}

void CorrespondenceCsvWriter::flush() {
  out_.flush();
  if (!out_) throw std::runtime_error(path_ + ": write failed");
}

void write_correspondences_csv(const std::string& path, const std::vector<CorrespondenceRecord>& rs) {
  CorrespondenceCsvWriter w(path, false);
  w.write(rs);
  w.flush();
}

std::vector<CorrespondenceRecord> read_correspondences_csv(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw IoError(path, 0, "cannot open");
  std::string line;
  long ln = 0;
  if (!std::getline(in, line)) throw IoError(path, 1, "empty file (expected a header line)");
  ++ln;
  if (!line.empty() && line.back() == '\r') line.pop_back();
  if (line != kCorrespondenceCsvHeader)
    throw IoError(path, ln, std::string("bad header, expected '") + kCorrespondenceCsvHeader + "'");
  std::vector<CorrespondenceRecord> out;
  while (std::getline(in, line)) {
    ++ln;
    if (line.empty() || line == "\r") continue;
    const auto f = detail::split_csv(line);
    if (f.size() != 9) throw IoError(path, ln, "expected 9 columns, got " + std::to_string(f.size()));
    CorrespondenceRecord r;
    r.sequence = f[0];
    if (r.sequence.empty()) throw IoError(path, ln, "empty sequence name");
    r.index = detail::parse_int(f[1], path, ln, "index");
    if (r.index < 0) throw IoError(path, ln, "negative scan index");
    static const char* names[6] = {"cell_x", "cell_y", "cell_z", "pred_x", "pred_y", "pred_z"};
    for (int k = 0; k < 3; ++k) r.cell[k] = parse_double(f[2 + k], path, ln, names[k]);
    for (int k = 0; k < 3; ++k) r.pred[k] = parse_double(f[5 + k], path, ln, names[3 + k]);
    if (!r.cell.allFinite() || !r.pred.allFinite()) throw IoError(path, ln, "non-finite coordinate");
    if (f[8] == "1")
      r.inlier = true;
    else if (f[8] == "0")
      r.inlier = false;
    else
      throw IoError(path, ln, "inlier must be 0 or 1, got '" + f[8] + "'");
    out.push_back(std::move(r));
  }
  return out;
}

}  // namespace reloc::eval
