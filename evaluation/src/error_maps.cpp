#include "tlsbim/evaluation/error_maps.hpp"

#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>

#include "image_files.hpp"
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
    if (!w.observed) return;  // no surface to measure against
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
    if (Status s = write_png(dir / (name + ".png"), colour); !s) return s.error();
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

Result<std::size_t> write_opening_images(const std::filesystem::path& dir, const proc::BuildingModel& model,
                                         const std::vector<proc::WallImage>& images) {
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) return make_error(Errc::io_error, dir.string() + ": cannot create the folder: " + ec.message());
  std::size_t written = 0;
  for (const proc::WallImage& img : images) {
    if (img.cols <= 0 || img.rows <= 0) continue;
    cv::Mat colour(img.rows, img.cols, CV_8UC3);
    for (int r = 0; r < img.rows; ++r) {
      for (int c = 0; c < img.cols; ++c) {
        cv::Vec3b bgr(0, 0, 0);
        switch (img.at(c, r)) {
          case proc::WallImage::occupied: bgr = cv::Vec3b(120, 200, 120); break;
          case proc::WallImage::empty: bgr = cv::Vec3b(255, 255, 255); break;
          case proc::WallImage::occluded: bgr = cv::Vec3b(150, 150, 150); break;
          case proc::WallImage::unseen: bgr = cv::Vec3b(0, 0, 0); break;
        }
        colour.at<cv::Vec3b>(img.rows - 1 - r, c) = bgr;  // the floor at the bottom
      }
    }
    // Drawn at about 1 cm per pixel whatever the cell, so that walls compare at one scale.
    const int scale = std::clamp(static_cast<int>(std::lround(img.cell / 0.01)), 1, 8);
    if (scale > 1) cv::resize(colour, colour, cv::Size(), scale, scale, cv::INTER_NEAREST);
    const double pixel = img.cell / scale;
    for (const proc::Opening& o : model.openings) {
      if (o.wall != img.wall) continue;
      const cv::Scalar ink = o.type == proc::Opening::Type::door ? cv::Scalar(0, 0, 220)
                             : o.type == proc::Opening::Type::window ? cv::Scalar(220, 0, 0) : cv::Scalar(200, 0, 200);
      const auto px = [&](double u) { return static_cast<int>(std::lround(u / pixel)); };
      const auto py = [&](double v) { return colour.rows - 1 - static_cast<int>(std::lround(v / pixel)); };
      const auto side = [&](cv::Point a, cv::Point b, proc::Opening::Side sig) {
        cv::line(colour, a, b, ink, sig == proc::Opening::Side::molding ? 3 : 1);
      };
      const cv::Point bl(px(o.u0), py(o.v0)), br(px(o.u1), py(o.v0)), tl(px(o.u0), py(o.v1)), tr(px(o.u1), py(o.v1));
      side(bl, tl, o.left);
      side(br, tr, o.right);
      side(tl, tr, o.top);
      side(bl, br, o.bottom);
      cv::putText(colour, o.id, cv::Point(px(o.u0) + 3, py(o.v1) + 14), cv::FONT_HERSHEY_SIMPLEX, 0.45, ink, 1);
    }
    std::string name = img.wall;
    std::replace(name.begin(), name.end(), '/', '_');
    if (Status s = write_png(dir / (name + ".png"), colour); !s) return s.error();
    ++written;
  }
  const std::string legend =
      "Per-wall opening images (the paper's Fig. 8 and 19): about 1 cm per pixel (each image cell a square of pixels), the floor at the bottom; green = wall "
      "points (occupied), white = empty (a station's ray reached the plane unobstructed and found no wall), grey = occluded "
      "(every ray blocked in front), black = unseen; openings found: doors red, windows blue, passages magenta, a thick side "
      "= molding found there, a thin one = reveal or none.\n";
  if (Status s = write_file_atomically(dir / "legend.txt", legend); !s) return s.error();
  return written;
}

}  // namespace tlsbim::eval
