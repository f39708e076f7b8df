// PNG and JPEG bytes of 8-bit BGR images (cv::Mat of CV_8UC3), through libpng and libjpeg
// directly: OpenCV's imgcodecs would load GDAL, GDCM and about 110 more shared libraries into
// every tlsbim process (about 100 ms of its start-up) for these two formats.
#pragma once

#include <cstdint>
#include <filesystem>
#include <span>
#include <string>
#include <vector>

#include "tlsbim/common/error.hpp"

namespace cv {
class Mat;
}

namespace tlsbim::eval {

// `bgr`: CV_8UC3.
Result<std::string> encode_png(const cv::Mat& bgr);
// Writes the PNG of `bgr` to `path` atomically (never half a file).
Status write_png(const std::filesystem::path& path, const cv::Mat& bgr);
// A CV_8UC3 image; `origin` (a file name) is named in the error.
Result<cv::Mat> decode_png(std::span<const std::uint8_t> bytes, const std::string& origin);
// quality 1..100, libjpeg's scale.
Result<std::vector<std::uint8_t>> encode_jpeg(const cv::Mat& bgr, int quality);

}  // namespace tlsbim::eval
