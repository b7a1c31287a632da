#pragma once
// An 8-bit RGB image read with libpng's simplified API, for the tests that look at rendered
// pictures (test_render's frames, test_viewer's screenshots of the viewer page).
#include <gtest/gtest.h>
#include <png.h>

#include <array>
#include <cstring>
#include <filesystem>
#include <vector>

namespace sm::testing {

struct Image {
  int width = 0, height = 0;
  std::vector<unsigned char> rgb;  // top row first
  std::array<int, 3> at(int x, int y) const {
    const size_t i = (static_cast<size_t>(y) * width + x) * 3;
    return {rgb[i], rgb[i + 1], rgb[i + 2]};
  }
};

/// Reads path as RGB (an alpha channel is composed onto black by libpng); a failure is a test
/// failure and gives an empty image.
inline Image read_png(const std::filesystem::path& path) {
  png_image img;
  std::memset(&img, 0, sizeof img);
  img.version = PNG_IMAGE_VERSION;
  Image out;
  if (!png_image_begin_read_from_file(&img, path.c_str())) {
    ADD_FAILURE() << path << ": " << img.message;
    return out;
  }
  img.format = PNG_FORMAT_RGB;
  out.width = static_cast<int>(img.width);
  out.height = static_cast<int>(img.height);
  out.rgb.resize(PNG_IMAGE_SIZE(img));
  if (!png_image_finish_read(&img, nullptr, out.rgb.data(), 0, nullptr)) {
    ADD_FAILURE() << path << ": " << img.message;
    out = Image{};
  }
  return out;
}

}  // namespace sm::testing
