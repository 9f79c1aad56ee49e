// 8-bit RGB images, PNG in and out, and the comparison the rendering regression tests use.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

namespace pipeslam {

struct Image {
  int width = 0, height = 0;
  std::vector<std::uint8_t> rgb;  // rows from the top, 3 bytes per pixel
  std::uint8_t* Pixel(int x, int y) { return rgb.data() + 3 * (static_cast<std::size_t>(y) * width + x); }
  const std::uint8_t* Pixel(int x, int y) const {
    return rgb.data() + 3 * (static_cast<std::size_t>(y) * width + x);
  }
};

// Throws std::runtime_error("<path>: <what is wrong>").
Image ReadPng(const std::filesystem::path& path);
// Written to a temporary file and renamed into place.
void WritePng(const Image& image, const std::filesystem::path& path);
// The PNG file's bytes (for HTTP replies).
std::string EncodePng(const Image& image);

// A pixel differs when any channel differs by more than threshold (0-255). The diff image shows
// differing pixels in red over a dimmed copy of the golden one.
struct ImageComparison {
  bool same_size = false;
  double differing_share = 1.0;
  int max_channel_difference = 255;
  Image diff;
};
ImageComparison CompareImages(const Image& actual, const Image& golden, int threshold);

}  // namespace pipeslam
