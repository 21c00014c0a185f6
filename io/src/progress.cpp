#include "reloc/io/progress.hpp"

#include <unistd.h>

#include <cstdio>

namespace reloc {

ProgressBar::ProgressBar(std::string label, long total, bool enabled)
    : label_(std::move(label)),
      total_(total),
      enabled_(enabled),
      tty_(isatty(STDERR_FILENO) != 0),
      start_(std::chrono::steady_clock::now()),
      last_(start_ - std::chrono::seconds(10)) {}

void ProgressBar::update(long done, const std::string& suffix) {
  if (!enabled_) return;
  const auto now = std::chrono::steady_clock::now();
  // Redraw at most 10x/s on a terminal; in logs (CI, pipes) a line every 2 s.
  const auto gap = tty_ ? std::chrono::milliseconds(100) : std::chrono::milliseconds(2000);
  if (now - last_ < gap && done < total_) return;
  last_ = now;
  const double el = std::chrono::duration<double>(now - start_).count();
  const double frac = total_ > 0 ? static_cast<double>(done) / total_ : 0.0;
  const double eta = frac > 0 ? el * (1 - frac) / frac : 0.0;
  const int width = 30, fill = static_cast<int>(frac * width);
  std::string bar(fill, '#');
  bar.resize(width, '.');
  std::fprintf(stderr, "%s%s [%s] %ld/%ld %3.0f%% %.0fs eta %.0fs %s%s", tty_ ? "\r" : "", label_.c_str(), bar.c_str(),
               done, total_, 100 * frac, el, eta, suffix.c_str(), tty_ ? "\033[K" : "\n");
  std::fflush(stderr);
}

void ProgressBar::finish(const std::string& suffix) {
  if (!enabled_) return;
  last_ = std::chrono::steady_clock::now() - std::chrono::seconds(10);
  update(total_, suffix);
  if (tty_) std::fprintf(stderr, "\n");
}

}  // namespace reloc
