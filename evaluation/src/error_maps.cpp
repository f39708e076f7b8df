#include "tlsbim/evaluation/error_maps.hpp"

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>

#include "tlsbim/common/file_io.hpp"
#include "tlsbim/common/parallel.hpp"

namespace tlsbim::eval {

Result<std::size_t> write_error_maps(const std::filesystem::path& dir, const proc::BuildingModel& model,
                                     const PointCloud& cloud_world, const ErrorMapOptions& options) {
  if (Status s = ensure_directory(dir); !s) return s.error();
  // Every wall's image at once (each reads the whole cloud), written one by one after.
  std::vector<cv::Mat> images(model.walls.size());
  parallel_for_each_index(model.walls.size(), options.threads, [&](std::size_t wi) {
    const proc::Wall& w = model.walls[wi];
    const auto room = std::find_if(model.rooms.begin(), model.rooms.end(), [&](const proc::Room& r) { return r.id == w.room; });
    if (room == model.rooms.end()) return;
    const Eigen::Vector3d n = w.plane.head<3>();
    const Eigen::Vector2d dir2 = (w.end - w.start).normalized();
    const double height = w.height;
    const int cols = std::max(1, static_cast<int>(std::ceil(w.width / options.pixel)));
    const int rows = std::max(1, static_cast<int>(std::ceil(height / options.pixel)));
    cv::Mat sum(rows, cols, CV_32F, cv::Scalar(0)), count(rows, cols, CV_32F, cv::Scalar(0));
    Eigen::AlignedBox2d box;
    box.extend(w.start);
    box.extend(w.end);
    box.min() -= Eigen::Vector2d::Constant(options.reach);
    box.max() += Eigen::Vector2d::Constant(options.reach);
    for (const auto& pf : cloud_world.points) {
      if (pf.x() < box.min().x() || pf.x() > box.max().x() || pf.y() < box.min().y() || pf.y() > box.max().y()) continue;
      const Eigen::Vector3d p = pf.cast<double>();
      const double e = n.dot(p) + w.plane.w();
      if (std::abs(e) > options.reach) continue;
      const double u = (p.head<2>() - w.start).dot(dir2);
      const double v = p.z() - room->floor_z;
      const int c = static_cast<int>(u / options.pixel), r = rows - 1 - static_cast<int>(v / options.pixel);
      if (c < 0 || r < 0 || c >= cols || r >= rows) continue;
      sum.at<float>(r, c) += static_cast<float>(e);
      count.at<float>(r, c) += 1.0f;
    }
    cv::Mat gray(rows, cols, CV_8U, cv::Scalar(0));
    cv::Mat empty(rows, cols, CV_8U, cv::Scalar(0));
    for (int r = 0; r < rows; ++r) {
      for (int c = 0; c < cols; ++c) {
        const float k = count.at<float>(r, c);
        if (k == 0) {
          empty.at<std::uint8_t>(r, c) = 255;
          continue;
        }
        const double e = sum.at<float>(r, c) / k;
        gray.at<std::uint8_t>(r, c) = static_cast<std::uint8_t>(std::clamp(127.5 + 127.5 * e / options.range, 0.0, 255.0));
      }
    }
    cv::Mat colour;
    cv::applyColorMap(gray, colour, cv::COLORMAP_JET);
    colour.setTo(cv::Scalar(255, 255, 255), empty);
    images[wi] = colour;
  });
  std::size_t written = 0;
  for (std::size_t wi = 0; wi < model.walls.size(); ++wi) {
    if (images[wi].empty()) continue;
    const cv::Mat& colour = images[wi];
    std::string name = model.walls[wi].id;
    std::replace(name.begin(), name.end(), '/', '_');
    if (!cv::imwrite((dir / (name + ".png")).string(), colour)) {
      return make_error(Errc::io_error, (dir / (name + ".png")).string() + ": cannot write the error map");
    }
    ++written;
  }
  char legend[256];
  std::snprintf(legend, sizeof legend,
                "Per-wall error maps: signed point-to-plane distance, %.0f mm pixels, colour scale -%.0f mm (blue) .. +%.0f mm (red), "
                "positive = into the room; white = no points.\n",
                1000 * options.pixel, 1000 * options.range, 1000 * options.range);
  if (Status s = write_file_atomically(dir / "legend.txt", legend); !s) return s.error();
  return written;
}

}  // namespace tlsbim::eval
