#pragma once
// The training log of one stage: a CSV row per optimisation step (epoch, step, loss components,
// learning rate, elapsed time). The loss and learning-rate curves are drawn from it by
// tools/plot/reloc-plot training. Torch-free.
#include <fstream>
#include <string>
#include <vector>

namespace reloc::trainer {

class TrainLog {
 public:
  // columns: the loss component names ("loss" first). resume_epoch > 0 keeps the rows of epochs
  // <= resume_epoch from an existing file (a resumed job continues the same log).
  TrainLog(const std::string& csv_path, std::vector<std::string> columns, int resume_epoch);
  void add(int epoch, long step, const std::vector<double>& values, double lr, double seconds);
  void flush();
  // Mean of each column over the rows of the last epoch logged.
  std::vector<double> last_epoch_means() const;

 private:
  std::string path_;
  std::vector<std::string> columns_;
  std::ofstream out_;
  struct Row {
    int epoch;
    long step;
    std::vector<double> v;
  };
  std::vector<Row> rows_;
};

}  // namespace reloc::trainer
