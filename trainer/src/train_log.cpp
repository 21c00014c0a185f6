#include "train_log.hpp"

#include <iomanip>
#include <sstream>
#include <stdexcept>

#include "reloc/io/text_parse.hpp"

namespace reloc::trainer {

TrainLog::TrainLog(const std::string& csv_path, std::vector<std::string> columns, int resume_epoch)
    : path_(csv_path), columns_(std::move(columns)) {
  // Keep the earlier epochs' rows of a resumed job; drop the partial epoch that was interrupted.
  if (resume_epoch > 0) {
    std::ifstream in(path_);
    std::string line;
    std::getline(in, line);  // header
    for (long lineno = 2; std::getline(in, line); ++lineno) {
      const std::vector<std::string> cells = split_fields(line);
      if (cells.size() != columns_.size() + 4) continue;
      std::vector<double> vals;
      try {
        for (const std::string& cell : cells) vals.push_back(parse_double(cell, path_, lineno, "a log value"));
      } catch (const IoError&) {
        continue;  // a row cut short by the interruption
      }
      if (static_cast<int>(vals[0]) > resume_epoch) continue;
      rows_.push_back({static_cast<int>(vals[0]), static_cast<long>(vals[1]),
                       std::vector<double>(vals.begin() + 2, vals.end() - 2)});
      rows_.back().v.push_back(vals[vals.size() - 2]);
      rows_.back().v.push_back(vals.back());
    }
  }
  // The training-curve picture is drawn from this file: tools/plot/reloc-plot training FILE.
  out_.open(path_, std::ios::trunc);
  if (!out_) throw std::runtime_error(path_ + ": cannot write the training log");
  out_ << "epoch,step";
  for (const auto& c : columns_) out_ << ',' << c;
  out_ << ",lr,time_s\n";
  out_ << std::setprecision(7);
  for (const Row& r : rows_) {
    out_ << r.epoch << ',' << r.step;
    for (double v : r.v) out_ << ',' << v;
    out_ << '\n';
  }
  out_.flush();
}

void TrainLog::add(int epoch, long step, const std::vector<double>& values, double lr, double seconds) {
  Row r{epoch, step, values};
  r.v.push_back(lr);
  r.v.push_back(seconds);
  out_ << epoch << ',' << step;
  for (double v : r.v) out_ << ',' << v;
  out_ << '\n';
  rows_.push_back(std::move(r));
}

void TrainLog::flush() { out_.flush(); }

std::vector<double> TrainLog::last_epoch_means() const {
  std::vector<double> m(columns_.size(), 0.0);
  if (rows_.empty()) return m;
  const int last = rows_.back().epoch;
  int n = 0;
  for (const Row& r : rows_) {
    if (r.epoch != last) continue;
    for (std::size_t c = 0; c < columns_.size(); ++c) m[c] += r.v[c];
    ++n;
  }
  for (double& v : m) v /= n;
  return m;
}

}  // namespace reloc::trainer
