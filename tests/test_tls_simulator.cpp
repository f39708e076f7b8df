// Ray-cast geometry against known rooms: points on the walls within the range noise, rays
// through open doors and glass, determinism by seed and independence of the thread count,
// finished rows streamed in order while the scan runs.
#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <cmath>

#include "tlsbim/common/pose.hpp"
#include "tlsbim/scene/scene_loader.hpp"
#include "tlsbim/scene/scene_mesh.hpp"
#include "tlsbim/simulators/tls_simulator.hpp"

namespace tlsbim::sim {
namespace {

// A closed 5 x 4 x 2.5 m box with no openings, no clutter and no mixed pixels.
const char* kClosedBox = R"(scene: closed-box
scanner: {horizontal_step_deg: 0.5, vertical_step_deg: 0.5, height: 1.2, range_noise: 0.002,
          range_noise_per_m: 0.0001, mixed_pixels: false}
rooms:
  - {id: box, floor: 0, ceiling: 2.5, outline: [[0,0], [5,0], [5,4], [0,4]]}
stations: [[2.5, 2.0]]
)";

Scene load_box_room() {
  auto scene = load_scene(std::string(TLSBIM_TEST_DATA) + "/box-room.yaml");
  EXPECT_TRUE(scene.ok()) << scene.error().message;
  return scene.value();
}

std::unique_ptr<TlsSimulator> make_simulator(const Scene& scene) {
  auto simulator = TlsSimulator::create(build_scene_mesh(scene), scene.scanner);
  EXPECT_TRUE(simulator.ok()) << simulator.error().message;
  return std::move(simulator).value();
}

// Signed distance of p to the nearest of the closed box's six planes.
double box_residual(const Eigen::Vector3f& p) {
  const double d[] = {p.x(), 5.0 - p.x(), p.y(), 4.0 - p.y(), p.z(), 2.5 - p.z()};
  double best = d[0];
  for (const double v : d) {
    if (std::abs(v) < std::abs(best)) best = v;
  }
  return best;
}

TEST(TlsSimulator, PatternFollowsTheScanProgram) {
  ScannerModel s;
  s.horizontal_step_deg = 0.5;
  s.vertical_step_deg = 0.5;
  auto p = make_scan_pattern(s);
  ASSERT_TRUE(p.ok());
  EXPECT_EQ(p->rows, 720);
  EXPECT_EQ(p->cols, 301);  // -60..+90 inclusive
  ScannerModel defaults;
  auto d = make_scan_pattern(defaults);
  ASSERT_TRUE(d.ok());
  EXPECT_GE(d->rays(), 1'000'000u);  // defaults give 1-3 M points per station
  EXPECT_LE(d->rays(), 3'000'000u);
}

TEST(TlsSimulator, ClosedBoxPointsLieOnItsWallsWithinTheNoise) {
  auto scene = parse_scene(kClosedBox, "closed-box");
  ASSERT_TRUE(scene.ok()) << scene.error().message;
  auto simulator = make_simulator(scene.value());
  const Pose T_world_scanner = pose_from_xyz_yaw(2.5, 2.0, 1.2, 0.3);
  ScanOptions options;
  options.seed = 5;
  ScanStats stats;
  const PointCloud cloud_scanner = simulator->scan(T_world_scanner, options, &stats);
  // Every ray meets the closed box: one return per ray.
  EXPECT_EQ(stats.rays, 720u * 301u);
  EXPECT_EQ(cloud_scanner.size(), stats.rays);
  EXPECT_EQ(stats.mixed_pixels, 0u);
  double sum = 0.0, sum2 = 0.0, worst = 0.0;
  for (const auto& p_scanner : cloud_scanner.points) {
    const Eigen::Vector3f p_world = T_world_scanner.cast<float>() * p_scanner;
    const double r = box_residual(p_world);
    sum += r;
    sum2 += r * r;
    worst = std::max(worst, std::abs(r));
  }
  const double n = static_cast<double>(cloud_scanner.size());
  const double rms = std::sqrt(sum2 / n);
  // sigma = 2 mm + 0.1 mm/m: between 2.0 and 2.6 mm over these ranges (oblique rays put
  // only part of the range error across the plane, so the RMS sits a little lower).
  EXPECT_NEAR(sum / n, 0.0, 0.0002);
  EXPECT_GT(rms, 0.0010);
  EXPECT_LT(rms, 0.0027);
  EXPECT_LT(worst, 6 * 0.0027);
}

TEST(TlsSimulator, RayThroughTheOpenDoorPasses) {
  const Scene scene = load_box_room();
  auto simulator = make_simulator(scene);
  // D1 is cut in the x = 5 wall at y 1.0..1.9, up to 2.0 m; its leaf stands open at y ~1.0.
  const auto through_door = simulator->cast({2.5, 1.6, 1.0}, {1, 0, 0});
  EXPECT_FALSE(through_door.has_value()) << "hit at range " << through_door->range;
  const auto wall = simulator->cast({2.5, 3.0, 1.0}, {1, 0, 0});
  ASSERT_TRUE(wall.has_value());
  EXPECT_NEAR(wall->range, 2.5, 1e-4);
  EXPECT_EQ(wall->material, Material::plaster);
  EXPECT_NEAR(wall->normal_world.x(), -1.0, 1e-6);
  // Above the door head the wall is closed again.
  const auto above = simulator->cast({2.5, 1.6, 2.2}, {1, 0, 0});
  ASSERT_TRUE(above.has_value());
  EXPECT_NEAR(above->range, 2.5, 1e-4);
}

TEST(TlsSimulator, RayMeetsTheClosedDoorLeaf) {
  const Scene scene = load_box_room();
  auto simulator = make_simulator(scene);
  // D2 is in the x = 0 wall at y 1.7..2.5, closed: its leaf sits just behind the wall face.
  const auto hit = simulator->cast({2.5, 2.1, 1.0}, {-1, 0, 0});
  ASSERT_TRUE(hit.has_value());
  EXPECT_GT(hit->range, 2.5 + 0.005);
  EXPECT_LT(hit->range, 2.5 + 0.1);
  EXPECT_EQ(hit->material, Material::paint);
}

TEST(TlsSimulator, RayThroughGlassSeesTheOutdoors) {
  const Scene scene = load_box_room();
  auto simulator = make_simulator(scene);
  // W1 is in the y = 0 wall at x 2.0..3.2, z 1.0..2.0, glazed; a facade stands at y = -6.
  const auto hit = simulator->cast({2.6, 2.0, 1.5}, {0, -1, 0});
  ASSERT_TRUE(hit.has_value());
  EXPECT_NEAR(hit->range, 8.0, 1e-4);
  EXPECT_EQ(hit->material, Material::outdoor);
  // Below the sill: wall.
  const auto sill = simulator->cast({2.6, 2.0, 0.5}, {0, -1, 0});
  ASSERT_TRUE(sill.has_value());
  EXPECT_NEAR(sill->range, 2.0, 1e-4);
}

TEST(TlsSimulator, DeterministicBySeedWhateverTheThreadCount) {
  const Scene scene = load_box_room();
  auto simulator = make_simulator(scene);
  const Pose T_world_scanner = pose_from_xyz_yaw(2.5, 2.0, 1.2, 0.0);
  ScanOptions one, two, other;
  one.seed = two.seed = 99;
  one.threads = 1;
  two.threads = 2;
  other.seed = 100;
  const PointCloud a = simulator->scan(T_world_scanner, one);
  const PointCloud b = simulator->scan(T_world_scanner, two);
  const PointCloud c = simulator->scan(T_world_scanner, other);
  ASSERT_EQ(a.size(), b.size());
  EXPECT_TRUE(std::equal(a.points.begin(), a.points.end(), b.points.begin()));
  EXPECT_TRUE(std::equal(a.intensity.begin(), a.intensity.end(), b.intensity.begin()));
  const bool same = a.size() == c.size() && std::equal(a.points.begin(), a.points.end(), c.points.begin());
  EXPECT_FALSE(same);
}

// What on_rows_done delivered, and whether it kept its promises while doing so.
struct RowStream {
  PointCloud points;
  std::size_t next_row = 0, calls = 0;
  bool tiled = true;       // each call starts where the previous ended, in rows and in points
  bool serialised = true;  // never two calls at once
  std::atomic<bool> inside{false};

  ScanOptions options(std::uint64_t seed, int threads) {
    ScanOptions o;
    o.seed = seed;
    o.threads = threads;
    o.on_rows_done = [this](const FinishedRows& rows) {
      if (inside.exchange(true)) serialised = false;
      tiled = tiled && rows.first_row == next_row && rows.row_count > 0 && rows.first_point == points.size() &&
              rows.points.size() == rows.intensity.size();
      for (std::size_t i = 0; i < rows.points.size(); ++i) points.push_back(rows.points[i], rows.intensity[i]);
      next_row = rows.first_row + rows.row_count;
      ++calls;
      inside = false;
    };
    return o;
  }
};

void expect_identical(const PointCloud& a, const PointCloud& b) {
  ASSERT_EQ(a.size(), b.size());
  EXPECT_TRUE(std::equal(a.points.begin(), a.points.end(), b.points.begin()));
  EXPECT_TRUE(std::equal(a.intensity.begin(), a.intensity.end(), b.intensity.begin()));
}

TEST(TlsSimulator, StreamedRowsConcatenateToTheScanWhateverTheThreadCount) {
  const Scene scene = load_box_room();  // mixed pixels on: rows depend on their next row
  auto simulator = make_simulator(scene);
  const Pose T_world_scanner = pose_from_xyz_yaw(2.5, 2.0, 1.2, 0.7);
  ScanOptions plain;
  plain.seed = 41;
  const PointCloud reference = simulator->scan(T_world_scanner, plain);
  ASSERT_GT(reference.size(), 100'000u);
  for (const int threads : {1, 2, 3}) {
    SCOPED_TRACE(threads);
    RowStream stream;
    const PointCloud returned = simulator->scan(T_world_scanner, stream.options(41, threads));
    EXPECT_TRUE(stream.tiled);
    EXPECT_TRUE(stream.serialised);
    EXPECT_EQ(stream.next_row, static_cast<std::size_t>(simulator->pattern().rows));
    EXPECT_GT(stream.calls, 1u);
    expect_identical(stream.points, reference);
    expect_identical(returned, reference);
  }
}

TEST(TlsSimulator, RowsAreDeliveredAsTheyFinishNotAtTheEnd) {
  const Scene scene = load_box_room();
  auto simulator = make_simulator(scene);
  const std::size_t rows = static_cast<std::size_t>(simulator->pattern().rows);
  const std::size_t cols = static_cast<std::size_t>(simulator->pattern().cols);
  // One worker casts rows in order, so when a range is handed out exactly the rows up to its
  // end have been cast: nothing waits for the rest of the scan.
  std::size_t rays_cast = 0, calls = 0;
  bool in_step = true;
  ScanOptions options;
  options.seed = 3;
  options.threads = 1;
  options.on_rays_done = [&](std::size_t n) { rays_cast += n; };
  options.on_rows_done = [&](const FinishedRows& done) {
    in_step = in_step && rays_cast == (done.first_row + done.row_count) * cols;
    if (calls++ == 0) {
      EXPECT_LT(rays_cast, rows * cols / 10);
    }
  };
  (void)simulator->scan(pose_from_xyz_yaw(2.5, 2.0, 1.2, 0.0), options);
  EXPECT_TRUE(in_step);
  EXPECT_GE(calls, 10u);
}

TEST(TlsSimulator, MixedPixelsOnlyWhenEnabled) {
  Scene scene = load_box_room();
  const Pose T_world_scanner = pose_from_xyz_yaw(2.5, 2.0, 1.2, 0.0);
  ScanStats with, without;
  make_simulator(scene)->scan(T_world_scanner, {}, &with);
  scene.scanner.mixed_pixels = false;
  make_simulator(scene)->scan(T_world_scanner, {}, &without);
  EXPECT_GT(with.mixed_pixels, 100u);  // door leaf, jambs, molding and window edges
  EXPECT_EQ(without.mixed_pixels, 0u);
}

TEST(TlsSimulator, IntensityFallsWithIncidence) {
  auto scene = parse_scene(kClosedBox, "closed-box");
  ASSERT_TRUE(scene.ok());
  auto simulator = make_simulator(scene.value());
  const PointCloud cloud = simulator->scan(pose_from_xyz_yaw(2.5, 2.0, 1.2, 0.0), {});
  // On the x = 5 wall, 2.5 m ahead: head-on at the foot of the perpendicular, about 45 deg
  // off near the wall's lower corners.
  double head_on = 0, oblique = 0;
  int n_head_on = 0, n_oblique = 0;
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    const Eigen::Vector3f p = cloud.points[i] + Eigen::Vector3f(2.5f, 2.0f, 1.2f);
    if (std::abs(p.x() - 5.0f) > 0.01f) continue;
    if (std::abs(p.y() - 2.0f) < 0.3f && std::abs(p.z() - 1.2f) < 0.3f) {
      head_on += cloud.intensity[i];
      ++n_head_on;
    } else if (p.y() < 0.3f && p.z() < 0.3f) {
      oblique += cloud.intensity[i];
      ++n_oblique;
    }
  }
  ASSERT_GT(n_head_on, 50);
  ASSERT_GT(n_oblique, 10);
  EXPECT_GT(head_on / n_head_on, oblique / n_oblique + 0.08);
}

TEST(TlsSimulator, RefusesAnEmptyMesh) {
  auto simulator = TlsSimulator::create(TriangleMesh{}, ScannerModel{});
  ASSERT_FALSE(simulator.ok());
  EXPECT_NE(simulator.error().message.find("no triangles"), std::string::npos);
}

}  // namespace
}  // namespace tlsbim::sim
