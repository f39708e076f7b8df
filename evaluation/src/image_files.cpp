#include "image_files.hpp"

#include <png.h>
// jpeglib.h needs FILE and size_t declared before it.
#include <cstdio>
#include <jpeglib.h>

#include <csetjmp>
#include <cstdlib>
#include <opencv2/core.hpp>

#include "tlsbim/common/file_io.hpp"

namespace tlsbim::eval {
namespace {

Status check_bgr(const cv::Mat& bgr, const char* what) {
  if (bgr.empty() || bgr.type() != CV_8UC3) return make_error(Errc::invalid_argument, std::string(what) + ": not an 8-bit BGR image");
  return {};
}

png_image png_header(const cv::Mat& bgr) {
  png_image image{};
  image.version = PNG_IMAGE_VERSION;
  image.width = static_cast<png_uint_32>(bgr.cols);
  image.height = static_cast<png_uint_32>(bgr.rows);
  image.format = PNG_FORMAT_BGR;
  return image;
}

// libjpeg reports a fatal error through error_exit, which must not return: back to setjmp.
struct JpegError {
  jpeg_error_mgr manager;
  std::jmp_buf back;
  char message[JMSG_LENGTH_MAX];
};

[[noreturn]] void jpeg_fail(j_common_ptr info) {
  auto* e = reinterpret_cast<JpegError*>(info->err);
  (*info->err->format_message)(info, e->message);
  std::longjmp(e->back, 1);
}

}  // namespace

Result<std::string> encode_png(const cv::Mat& bgr) {
  if (Status s = check_bgr(bgr, "PNG"); !s) return s.error();
  png_image image = png_header(bgr);
  const auto stride = static_cast<png_int_32>(bgr.step[0]);
  // One pass into a buffer of libpng's bound for the image (asking for the size first
  // compresses twice); the fast deflate: error maps and opening images are flat colour areas.
  image.flags |= PNG_IMAGE_FLAG_FAST;
  png_alloc_size_t size = PNG_IMAGE_PNG_SIZE_MAX(image);
  std::string bytes(size, '\0');
  if (!png_image_write_to_memory(&image, bytes.data(), &size, 0, bgr.data, stride, nullptr)) {
    return make_error(Errc::invalid_argument, std::string("PNG: ") + image.message);
  }
  bytes.resize(size);
  return bytes;
}

Status write_png(const std::filesystem::path& path, const cv::Mat& bgr) {
  auto bytes = encode_png(bgr);
  if (!bytes) return make_error(Errc::invalid_argument, path.string() + ": " + bytes.error().message);
  return write_file_atomically(path, *bytes);
}

Result<cv::Mat> decode_png(std::span<const std::uint8_t> bytes, const std::string& origin) {
  png_image image{};
  image.version = PNG_IMAGE_VERSION;
  if (!png_image_begin_read_from_memory(&image, bytes.data(), bytes.size())) {
    return make_error(Errc::parse_error, origin + ": not a PNG (" + image.message + ")");
  }
  image.format = PNG_FORMAT_BGR;
  cv::Mat bgr(static_cast<int>(image.height), static_cast<int>(image.width), CV_8UC3);
  if (!png_image_finish_read(&image, nullptr, bgr.data, static_cast<png_int_32>(bgr.step[0]), nullptr)) {
    png_image_free(&image);
    return make_error(Errc::parse_error, origin + ": broken PNG (" + image.message + ")");
  }
  return bgr;
}

Result<std::vector<std::uint8_t>> encode_jpeg(const cv::Mat& bgr, int quality) {
  if (Status s = check_bgr(bgr, "JPEG"); !s) return s.error();
  jpeg_compress_struct info{};
  JpegError error{};
  info.err = jpeg_std_error(&error.manager);
  error.manager.error_exit = jpeg_fail;
  unsigned char* out = nullptr;
  unsigned long size = 0;  // NOLINT(google-runtime-int): libjpeg's type
  if (setjmp(error.back)) {
    jpeg_destroy_compress(&info);
    std::free(out);
    return make_error(Errc::invalid_argument, std::string("JPEG: ") + error.message);
  }
  jpeg_create_compress(&info);
  jpeg_mem_dest(&info, &out, &size);
  info.image_width = static_cast<JDIMENSION>(bgr.cols);
  info.image_height = static_cast<JDIMENSION>(bgr.rows);
  info.input_components = 3;
  info.in_color_space = JCS_EXT_BGR;  // libjpeg-turbo
  jpeg_set_defaults(&info);
  jpeg_set_quality(&info, quality, TRUE);
  jpeg_start_compress(&info, TRUE);
  while (info.next_scanline < info.image_height) {
    JSAMPROW row = const_cast<JSAMPROW>(bgr.ptr<std::uint8_t>(static_cast<int>(info.next_scanline)));
    jpeg_write_scanlines(&info, &row, 1);
  }
  jpeg_finish_compress(&info);
  std::vector<std::uint8_t> bytes(out, out + size);
  jpeg_destroy_compress(&info);
  std::free(out);
  return bytes;
}

}  // namespace tlsbim::eval
