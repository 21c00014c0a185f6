// PNG through libpng's simplified API (png_image): no setjmp error handling to get wrong.
#include <png.h>

#include <cstring>
#include <stdexcept>

#include "reloc/plot/plot.hpp"

namespace reloc::plot {

void write_png(const std::string& path, const Canvas& canvas) {
  png_image img;
  std::memset(&img, 0, sizeof(img));
  img.version = PNG_IMAGE_VERSION;
  img.width = png_uint_32(canvas.width());
  img.height = png_uint_32(canvas.height());
  img.format = PNG_FORMAT_RGB;
  if (!png_image_write_to_file(&img, path.c_str(), 0, canvas.pixels().data(), 0, nullptr)) {
    const std::string msg = img.message;
    png_image_free(&img);
    throw std::runtime_error(path + ": cannot write PNG: " + msg);
  }
}

Canvas read_png(const std::string& path) {
  png_image img;
  std::memset(&img, 0, sizeof(img));
  img.version = PNG_IMAGE_VERSION;
  if (!png_image_begin_read_from_file(&img, path.c_str()))
    throw std::runtime_error(path + ": not a readable PNG: " + img.message);
  img.format = PNG_FORMAT_RGB;
  if (img.width == 0 || img.height == 0 || img.width > 32768 || img.height > 32768) {
    png_image_free(&img);
    throw std::runtime_error(path + ": PNG size out of range");
  }
  std::vector<uint8_t> buf(PNG_IMAGE_SIZE(img));
  if (!png_image_finish_read(&img, nullptr, buf.data(), 0, nullptr)) {
    const std::string msg = img.message;
    png_image_free(&img);
    throw std::runtime_error(path + ": corrupt PNG: " + msg);
  }
  Canvas c(int(img.width), int(img.height));
  for (int y = 0; y < c.height(); ++y)
    for (int x = 0; x < c.width(); ++x) {
      const std::size_t i = (std::size_t(y) * img.width + x) * 3;
      c.set(x, y, {buf[i], buf[i + 1], buf[i + 2]});
    }
  return c;
}

}  // namespace reloc::plot
