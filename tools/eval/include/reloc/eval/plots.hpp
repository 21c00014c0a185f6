#pragma once
// The evaluation pictures (PNG, optionally SVG with titles and legends next to each PNG).
#include <string>
#include <vector>

#include "reloc/common/dataset.hpp"
#include "reloc/eval/metrics.hpp"
#include "reloc/eval/per_class.hpp"

namespace reloc::eval {

struct PlotOptions {
  int width = 900, height = 700;
  double vmax = 5.0;  // heat-map cap for position errors (m), as in the paper's Fig. 6/7
  bool svg = false;   // also write <stem>.svg
};

// Lower-case file-name form of a method/sequence name: [a-z0-9_-] only, never empty.
std::string slug(const std::string& name);

// Top-down (x, y) trajectory: the GT trajectory of the whole sequence as a grey line, each
// estimate as a dot coloured by its position error (blue -> red, capped at vmax), failures as black
// dots on the GT position, and a colour bar.
void plot_trajectory(const std::string& png_path, const std::string& title,
                     const std::vector<QueryEval>& queries, const Sequence& gt,
                     const PlotOptions& opt = {});
// Translation error (top) and rotation error (bottom) against the scan index; failures as red
// dots on the x axis.
void plot_errors_over_time(const std::string& png_path, const std::string& title,
                           const std::vector<QueryEval>& queries, const PlotOptions& opt = {});
// Median regression error (left) and inlier ratio (right) per class, one bar per method.
void plot_per_class(const std::string& png_path, const std::vector<std::string>& methods,
                    const std::vector<std::vector<ClassStats>>& stats, const PlotOptions& opt = {});

}  // namespace reloc::eval
