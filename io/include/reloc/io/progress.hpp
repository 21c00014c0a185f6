#pragma once
// A terminal progress bar (stderr) for long work: simulation, training epochs, replay.
#include <chrono>
#include <string>

namespace reloc {

class ProgressBar {
 public:
  ProgressBar(std::string label, long total, bool enabled = true);
  void update(long done, const std::string& suffix = "");
  void finish(const std::string& suffix = "");

 private:
  std::string label_;
  long total_;
  bool enabled_;
  bool tty_;
  std::chrono::steady_clock::time_point start_, last_;
};

}  // namespace reloc
