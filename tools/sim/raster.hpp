#pragma once
// A tiny RGB rasteriser (filled polygons, discs, thick lines) with PNG output via libpng, for
// previews that can be looked at without an SVG renderer.
#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

namespace reloc::sim {

struct Rgb {
  uint8_t r = 0, g = 0, b = 0;
};

class Image {
 public:
  Image(int w, int h, Rgb bg);
  int width() const { return w_; }
  int height() const { return h_; }
  void blend(int x, int y, Rgb c, double alpha);
  void polygon(const std::vector<Eigen::Vector2d>& pts, Rgb c, double alpha = 1.0);  // convex or not
  void disc(double cx, double cy, double r, Rgb c, double alpha = 1.0);
  void line(double x0, double y0, double x1, double y1, double width, Rgb c, double alpha = 1.0);
  void save_png(const std::string& path) const;  // throws std::runtime_error

 private:
  int w_, h_;
  std::vector<uint8_t> px_;
};

}  // namespace reloc::sim
