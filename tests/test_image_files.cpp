// The error maps' and the report's image files (evaluation/src/image_files.*, libpng and
// libjpeg) against OpenCV's codecs as the independent reader and writer.
#include <gtest/gtest.h>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include <filesystem>
#include <fstream>

#include "../evaluation/src/image_files.hpp"
#include "tlsbim/common/random.hpp"

namespace tlsbim {
namespace {

cv::Mat noise_image(int width, int height, std::uint64_t seed) {
  Rng rng(seed);
  cv::Mat bgr(height, width, CV_8UC3);
  for (int r = 0; r < height; ++r) {
    for (int c = 0; c < width * 3; ++c) bgr.ptr<std::uint8_t>(r)[c] = static_cast<std::uint8_t>(rng.uniform() * 256.0);
  }
  return bgr;
}

std::span<const std::uint8_t> bytes_of(const std::string& s) { return {reinterpret_cast<const std::uint8_t*>(s.data()), s.size()}; }

bool same_pixels(const cv::Mat& a, const cv::Mat& b) {
  return a.size() == b.size() && a.type() == b.type() && cv::norm(a, b, cv::NORM_INF) == 0.0;
}

TEST(ImageFiles, PngRoundTripsAndOpenCvReadsItPixelForPixel) {
  const cv::Mat image = noise_image(37, 23, 5);  // odd sizes: no row padding hides a stride error
  auto png = eval::encode_png(image);
  ASSERT_TRUE(png) << png.error().message;
  auto back = eval::decode_png(bytes_of(*png), "noise.png");
  ASSERT_TRUE(back) << back.error().message;
  EXPECT_TRUE(same_pixels(*back, image));
  const std::vector<std::uint8_t> raw(png->begin(), png->end());
  EXPECT_TRUE(same_pixels(cv::imdecode(raw, cv::IMREAD_COLOR), image)) << "OpenCV reads other pixels";
}

TEST(ImageFiles, ReadsAPngOpenCvWrote) {
  const cv::Mat image = noise_image(64, 9, 6);
  std::vector<std::uint8_t> png;
  ASSERT_TRUE(cv::imencode(".png", image, png));
  auto back = eval::decode_png(png, "opencv.png");
  ASSERT_TRUE(back) << back.error().message;
  EXPECT_TRUE(same_pixels(*back, image));
}

TEST(ImageFiles, JpegDecodesToTheImageWithinItsLoss) {
  // A smooth gradient: at quality 85, JPEG's loss stays a few grey levels.
  cv::Mat image(48, 80, CV_8UC3);
  for (int r = 0; r < image.rows; ++r) {
    for (int c = 0; c < image.cols; ++c) image.at<cv::Vec3b>(r, c) = cv::Vec3b(static_cast<std::uint8_t>(3 * c), static_cast<std::uint8_t>(5 * r), 128);
  }
  auto jpeg = eval::encode_jpeg(image, 85);
  ASSERT_TRUE(jpeg) << jpeg.error().message;
  ASSERT_GT(jpeg->size(), 100u);
  const cv::Mat back = cv::imdecode(*jpeg, cv::IMREAD_COLOR);
  ASSERT_EQ(back.size(), image.size());
  EXPECT_LT(cv::norm(back, image, cv::NORM_L1) / static_cast<double>(image.total() * 3), 2.0) << "mean grey levels off";
}

TEST(ImageFiles, BadInputIsAnErrorThatNamesIt) {
  auto not_png = eval::decode_png(bytes_of("GIF89a and more"), "wall-3.png");
  ASSERT_FALSE(not_png);
  EXPECT_NE(not_png.error().message.find("wall-3.png: not a PNG"), std::string::npos) << not_png.error().message;
  auto png = eval::encode_png(noise_image(8, 8, 7));
  ASSERT_TRUE(png);
  auto cut = eval::decode_png(bytes_of(png->substr(0, png->size() / 2)), "cut.png");
  ASSERT_FALSE(cut);
  EXPECT_NE(cut.error().message.find("cut.png"), std::string::npos) << cut.error().message;
  EXPECT_FALSE(eval::encode_png(cv::Mat()));
  EXPECT_FALSE(eval::encode_jpeg(cv::Mat(4, 4, CV_32FC1), 85));
  const auto nowhere = std::filesystem::temp_directory_path() / "tlsbim-no-such-dir" / "a.png";
  auto written = eval::write_png(nowhere, noise_image(4, 4, 8));
  ASSERT_FALSE(written);
  EXPECT_NE(written.error().message.find(nowhere.string()), std::string::npos) << written.error().message;
}

}  // namespace
}  // namespace tlsbim
