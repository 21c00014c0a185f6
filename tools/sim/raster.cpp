#include "raster.hpp"

#include <png.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <stdexcept>

namespace reloc::sim {

Image::Image(int w, int h, Rgb bg) : w_(w), h_(h), px_(static_cast<std::size_t>(w) * h * 3) {
  if (w <= 0 || h <= 0 || w > 20000 || h > 20000) throw std::invalid_argument("bad image size");
  for (std::size_t i = 0; i < px_.size(); i += 3) {
    px_[i] = bg.r;
    px_[i + 1] = bg.g;
    px_[i + 2] = bg.b;
  }
}

void Image::blend(int x, int y, Rgb c, double a) {
  if (x < 0 || y < 0 || x >= w_ || y >= h_) return;
  uint8_t* p = &px_[(static_cast<std::size_t>(y) * w_ + x) * 3];
  const auto mix = [a](uint8_t o, uint8_t n) { return static_cast<uint8_t>(std::lround(o + a * (n - o))); };
  p[0] = mix(p[0], c.r);
  p[1] = mix(p[1], c.g);
  p[2] = mix(p[2], c.b);
}

void Image::polygon(const std::vector<Eigen::Vector2d>& pts, Rgb c, double alpha) {
  if (pts.size() < 3) return;
  double ymin = 1e18, ymax = -1e18;
  for (const auto& p : pts) ymin = std::min(ymin, p.y()), ymax = std::max(ymax, p.y());
  const int y0 = std::max(0, static_cast<int>(std::floor(ymin))), y1 = std::min(h_ - 1, static_cast<int>(std::ceil(ymax)));
  std::vector<double> xs;
  for (int y = y0; y <= y1; ++y) {  // scanline, even-odd rule, sampled at pixel centres
    const double yc = y + 0.5;
    xs.clear();
    for (std::size_t i = 0; i < pts.size(); ++i) {
      const auto& a = pts[i];
      const auto& b = pts[(i + 1) % pts.size()];
      if ((a.y() <= yc) != (b.y() <= yc)) xs.push_back(a.x() + (yc - a.y()) / (b.y() - a.y()) * (b.x() - a.x()));
    }
    std::sort(xs.begin(), xs.end());
    for (std::size_t k = 0; k + 1 < xs.size(); k += 2) {
      const int xa = std::max(0, static_cast<int>(std::ceil(xs[k] - 0.5)));
      const int xb = std::min(w_ - 1, static_cast<int>(std::floor(xs[k + 1] - 0.5)));
      for (int x = xa; x <= xb; ++x) blend(x, y, c, alpha);
    }
  }
}

void Image::disc(double cx, double cy, double r, Rgb c, double alpha) {
  r = std::max(r, 0.5);
  const int x0 = static_cast<int>(std::floor(cx - r)), x1 = static_cast<int>(std::ceil(cx + r));
  const int y0 = static_cast<int>(std::floor(cy - r)), y1 = static_cast<int>(std::ceil(cy + r));
  for (int y = y0; y <= y1; ++y)
    for (int x = x0; x <= x1; ++x) {
      const double dx = x + 0.5 - cx, dy = y + 0.5 - cy;
      if (dx * dx + dy * dy <= r * r) blend(x, y, c, alpha);
    }
}

void Image::line(double x0, double y0, double x1, double y1, double width, Rgb c, double alpha) {
  const Eigen::Vector2d a(x0, y0), b(x1, y1);
  Eigen::Vector2d d = b - a;
  if (d.norm() < 1e-9) return disc(x0, y0, 0.5 * width, c, alpha);
  d.normalize();
  const Eigen::Vector2d n(-d.y() * 0.5 * width, d.x() * 0.5 * width);
  polygon({a + n, b + n, b - n, a - n}, c, alpha);
}

void Image::save_png(const std::string& path) const {
  FILE* f = std::fopen(path.c_str(), "wb");
  if (!f) throw std::runtime_error("cannot write '" + path + "'");
  png_structp png = png_create_write_struct(PNG_LIBPNG_VER_STRING, nullptr, nullptr, nullptr);
  png_infop info = png ? png_create_info_struct(png) : nullptr;
  if (!png || !info || setjmp(png_jmpbuf(png))) {
    png_destroy_write_struct(&png, &info);
    std::fclose(f);
    throw std::runtime_error("libpng failed writing '" + path + "'");
  }
  png_init_io(png, f);
  png_set_IHDR(png, info, static_cast<png_uint_32>(w_), static_cast<png_uint_32>(h_), 8, PNG_COLOR_TYPE_RGB,
               PNG_INTERLACE_NONE, PNG_COMPRESSION_TYPE_DEFAULT, PNG_FILTER_TYPE_DEFAULT);
  png_write_info(png, info);
  for (int y = 0; y < h_; ++y)
    png_write_row(png, const_cast<png_bytep>(&px_[static_cast<std::size_t>(y) * w_ * 3]));
  png_write_end(png, nullptr);
  png_destroy_write_struct(&png, &info);
  if (std::fclose(f) != 0) throw std::runtime_error("failed writing '" + path + "'");
}

}  // namespace reloc::sim
