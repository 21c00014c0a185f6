// Raster canvas: anti-aliased lines/dots by pixel coverage (distance to the shape), which is simple,
// exact enough for plots and cheap because every shape is clipped to the canvas first.
#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "internal.hpp"
#include "reloc/plot/plot.hpp"

namespace reloc::plot {
namespace {

// Pixel bounding box of a shape, expanded by `pad` and clipped to the canvas; false when empty
// or when the coordinates are not finite.
bool clip_box(double x0, double y0, double x1, double y1, double pad, int w, int h, int& bx0,
              int& by0, int& bx1, int& by1) {
  if (!std::isfinite(x0) || !std::isfinite(y0) || !std::isfinite(x1) || !std::isfinite(y1))
    return false;
  const double lx = std::max(std::floor(std::min(x0, x1) - pad), 0.0);
  const double ly = std::max(std::floor(std::min(y0, y1) - pad), 0.0);
  const double hx = std::min(std::ceil(std::max(x0, x1) + pad), double(w - 1));
  const double hy = std::min(std::ceil(std::max(y0, y1) + pad), double(h - 1));
  if (lx > hx || ly > hy) return false;
  bx0 = int(lx), by0 = int(ly), bx1 = int(hx), by1 = int(hy);
  return true;
}

}  // namespace

Canvas::Canvas(int width, int height, Rgb background) : width_(width), height_(height) {
  if (width <= 0 || height <= 0 || width > 32768 || height > 32768)
    throw std::invalid_argument("Canvas: size must be in 1..32768, got " + std::to_string(width) +
                                "x" + std::to_string(height));
  px_.resize(std::size_t(width) * height * 3);
  for (std::size_t i = 0; i < px_.size(); i += 3) {
    px_[i] = background.r;
    px_[i + 1] = background.g;
    px_[i + 2] = background.b;
  }
}

Rgb Canvas::get(int x, int y) const {
  if (x < 0 || y < 0 || x >= width_ || y >= height_)
    throw std::out_of_range("Canvas::get outside the canvas");
  const std::size_t i = (std::size_t(y) * width_ + x) * 3;
  return {px_[i], px_[i + 1], px_[i + 2]};
}

void Canvas::set(int x, int y, Rgb c) {
  if (x < 0 || y < 0 || x >= width_ || y >= height_) return;
  const std::size_t i = (std::size_t(y) * width_ + x) * 3;
  px_[i] = c.r;
  px_[i + 1] = c.g;
  px_[i + 2] = c.b;
}

void Canvas::blend(int x, int y, Rgb c, double alpha) {
  if (x < 0 || y < 0 || x >= width_ || y >= height_ || !(alpha > 0)) return;
  alpha = std::min(alpha, 1.0);
  const std::size_t i = (std::size_t(y) * width_ + x) * 3;
  auto mix = [alpha](uint8_t dst, uint8_t src) {
    return uint8_t(std::lround(dst * (1.0 - alpha) + src * alpha));
  };
  px_[i] = mix(px_[i], c.r);
  px_[i + 1] = mix(px_[i + 1], c.g);
  px_[i + 2] = mix(px_[i + 2], c.b);
}

void Canvas::line(double x0, double y0, double x1, double y1, Rgb c, double width) {
  const double half = std::max(width, 0.5) / 2.0;
  int bx0, by0, bx1, by1;
  if (!clip_box(x0, y0, x1, y1, half + 1.0, width_, height_, bx0, by0, bx1, by1)) return;
  const double dx = x1 - x0, dy = y1 - y0;
  const double len2 = dx * dx + dy * dy;
  for (int y = by0; y <= by1; ++y) {
    for (int x = bx0; x <= bx1; ++x) {
      // Distance from the pixel centre to the segment.
      double t = len2 > 0 ? ((x - x0) * dx + (y - y0) * dy) / len2 : 0.0;
      t = std::clamp(t, 0.0, 1.0);
      const double ex = x - (x0 + t * dx), ey = y - (y0 + t * dy);
      const double d = std::sqrt(ex * ex + ey * ey);
      const double cover = std::clamp(half + 0.5 - d, 0.0, 1.0);
      if (cover > 0) blend(x, y, c, cover);
    }
  }
}

void Canvas::polyline(const std::vector<double>& xs, const std::vector<double>& ys, Rgb c,
                      double width) {
  const std::size_t n = std::min(xs.size(), ys.size());
  for (std::size_t i = 1; i < n; ++i) {
    if (std::isfinite(xs[i - 1]) && std::isfinite(ys[i - 1]) && std::isfinite(xs[i]) &&
        std::isfinite(ys[i]))
      line(xs[i - 1], ys[i - 1], xs[i], ys[i], c, width);
  }
}

void Canvas::dot(double cx, double cy, double radius, Rgb c) {
  int bx0, by0, bx1, by1;
  if (!(radius > 0) || !clip_box(cx, cy, cx, cy, radius + 1.0, width_, height_, bx0, by0, bx1, by1))
    return;
  for (int y = by0; y <= by1; ++y) {
    for (int x = bx0; x <= bx1; ++x) {
      const double d = std::hypot(x - cx, y - cy);
      const double cover = std::clamp(radius + 0.5 - d, 0.0, 1.0);
      if (cover > 0) blend(x, y, c, cover);
    }
  }
}

void Canvas::fill_rect(int x0, int y0, int x1, int y1, Rgb c) {
  if (x0 > x1) std::swap(x0, x1);
  if (y0 > y1) std::swap(y0, y1);
  x0 = std::max(x0, 0), y0 = std::max(y0, 0);
  x1 = std::min(x1, width_ - 1), y1 = std::min(y1, height_ - 1);
  for (int y = y0; y <= y1; ++y)
    for (int x = x0; x <= x1; ++x) set(x, y, c);
}

void Canvas::rect(int x0, int y0, int x1, int y1, Rgb c) {
  fill_rect(x0, y0, x1, y0, c);
  fill_rect(x0, y1, x1, y1, c);
  fill_rect(x0, y0, x0, y1, c);
  fill_rect(x1, y0, x1, y1, c);
}

int Canvas::text_width(const std::string& s, int scale) {
  return s.empty() ? 0 : int(s.size()) * 6 * scale - scale;  // 5 columns + 1 spacing
}

int Canvas::text(int x, int y, const std::string& s, Rgb c, int scale) {
  scale = std::max(scale, 1);
  int cx = x;
  for (char ch : s) {
    if (const auto* g = detail::glyph(ch)) {
      for (int row = 0; row < 7; ++row)
        for (int col = 0; col < 5; ++col)
          if ((*g)[row] & (1u << (4 - col)))
            fill_rect(cx + col * scale, y + row * scale, cx + col * scale + scale - 1,
                      y + row * scale + scale - 1, c);
    }
    cx += 6 * scale;
  }
  return text_width(s, scale);
}

}  // namespace reloc::plot
