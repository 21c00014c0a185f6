#include <algorithm>
#include <cmath>
#include <cstdio>

#include "reloc/plot/plot.hpp"

namespace reloc::plot {

Rgb palette(std::size_t i) {
  static const Rgb tab10[10] = {{31, 119, 180}, {255, 127, 14}, {44, 160, 44},  {214, 39, 40},
                                {148, 103, 189}, {140, 86, 75}, {227, 119, 194}, {127, 127, 127},
                                {188, 189, 34},  {23, 190, 207}};
  return tab10[i % 10];
}

Rgb heat_color(double value, double vmax) {
  if (!std::isfinite(value) || !(vmax > 0)) return kGrey;
  // Piecewise-linear jet-like ramp through 5 stops; values above vmax saturate at red.
  static const double stops[5][3] = {
      {0, 0, 255}, {0, 200, 255}, {40, 210, 40}, {255, 220, 0}, {220, 0, 0}};
  const double t = std::clamp(value / vmax, 0.0, 1.0) * 4.0;
  const int i = std::min(int(t), 3);
  const double f = t - i;
  auto ch = [&](int k) { return uint8_t(std::lround(stops[i][k] * (1 - f) + stops[i + 1][k] * f)); };
  return {ch(0), ch(1), ch(2)};
}

std::string to_hex(Rgb c) {
  char buf[8];
  std::snprintf(buf, sizeof(buf), "#%02x%02x%02x", c.r, c.g, c.b);
  return buf;
}

}  // namespace reloc::plot
