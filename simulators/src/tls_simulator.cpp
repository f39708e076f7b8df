#include "tlsbim/simulators/tls_simulator.hpp"

#include <embree3/rtcore.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstring>
#include <mutex>
#include <thread>

#include "tlsbim/common/pose.hpp"
#include "tlsbim/common/random.hpp"
#include "tlsbim/scene/scene_mesh.hpp"

namespace tlsbim::sim {
namespace {

// Closest range a TLS measures (Faro Focus/Photon class instruments: about 0.6 m).
constexpr float kMinRange = 0.3f;
// A neighbouring sample this far off the plane of a sample's surface (behind it) lies on
// another surface: an edge the beam straddles. Measured off the plane, not as a range
// difference, so that a wall at oblique incidence, whose neighbouring ranges differ by
// r tan(incidence) times the step, is not taken for an edge.
constexpr float kEdgeJump = 0.05f;
// Share of edge samples that come back as mixed pixels.
constexpr double kMixedPixelProbability = 0.5;

constexpr float kNoReturn = -1.0f;
// Rows a worker takes at a time (it casts one extra look-ahead row per block).
constexpr std::size_t kRowsPerBlock = 24;

class EmbreeTls final : public TlsSimulator {
 public:
  EmbreeTls(RTCDevice device, RTCScene scene, std::vector<std::uint8_t> materials, const ScannerModel& scanner,
            const ScanPattern& pattern)
      : device_(device), scene_(scene), materials_(std::move(materials)), scanner_(scanner), pattern_(pattern) {
    for (int c = 0; c < pattern_.cols; ++c) {
      const double e = pattern_.elevation_min_rad + c * pattern_.vertical_step_rad;
      cos_elevation_.push_back(std::cos(e));
      sin_elevation_.push_back(std::sin(e));
    }
  }
  ~EmbreeTls() override {
    rtcReleaseScene(scene_);
    rtcReleaseDevice(device_);
  }
  EmbreeTls(const EmbreeTls&) = delete;
  EmbreeTls& operator=(const EmbreeTls&) = delete;

  const ScanPattern& pattern() const override { return pattern_; }

  std::optional<RayHit> cast(const Eigen::Vector3d& origin, const Eigen::Vector3d& direction) const override {
    RTCIntersectContext context;
    rtcInitIntersectContext(&context);
    RTCRayHit rh = make_ray(origin.cast<float>(), direction.normalized().cast<float>());
    rtcIntersect1(scene_, &context, &rh);
    if (rh.hit.geomID == RTC_INVALID_GEOMETRY_ID) return std::nullopt;
    RayHit hit;
    hit.range = rh.ray.tfar;
    Eigen::Vector3d n(rh.hit.Ng_x, rh.hit.Ng_y, rh.hit.Ng_z);
    n.normalize();
    if (n.dot(direction) > 0) n = -n;
    hit.normal_world = n;
    hit.material = static_cast<Material>(materials_[rh.hit.primID]);
    return hit;
  }

  PointCloud scan(const Eigen::Isometry3d& T_world_scanner, const ScanOptions& options, ScanStats* stats) const override {
    const auto t_start = std::chrono::steady_clock::now();
    const auto rows = static_cast<std::size_t>(pattern_.rows), cols = static_cast<std::size_t>(pattern_.cols);
    // Each row writes its returns into its own slot of the output. Workers take blocks of
    // rows and cast one row behind and one ahead, which the mixed-pixel test needs (the
    // neighbours in the previous and the next row); a block's first rows are cast twice. Finished blocks are compacted in
    // row order as soon as all blocks before them are done (so finished rows can be streamed
    // while the scan runs): the compacted prefix only ever overwrites slots of rows already
    // compacted, never those of rows still being cast.
    PointCloud cloud_scanner;
    cloud_scanner.points.resize(rows * cols);
    cloud_scanner.intensity.resize(rows * cols);
    const std::size_t blocks = (rows + kRowsPerBlock - 1) / kRowsPerBlock;
    std::vector<std::size_t> returns(rows, 0);
    std::vector<char> block_done(blocks, 0);
    std::mutex compact_mutex;  // guards block_done, next_block, total; serialises on_rows_done
    std::size_t next_block = 0, total = 0;
    std::atomic<std::size_t> mixed{0};
    const Frame frame{T_world_scanner.linear().cast<float>(), T_world_scanner.translation().cast<float>()};
    const auto compact_finished_blocks = [&] {  // with compact_mutex held
      const std::size_t first_row = next_block * kRowsPerBlock, first_point = total;
      for (; next_block < blocks && block_done[next_block] != 0; ++next_block) {
        const std::size_t r0 = next_block * kRowsPerBlock, r1 = std::min(rows, r0 + kRowsPerBlock);
        for (std::size_t r = r0; r < r1; ++r) {
          const std::size_t from = r * cols;
          if (from != total) {
            std::copy_n(cloud_scanner.points.begin() + static_cast<std::ptrdiff_t>(from), returns[r],
                        cloud_scanner.points.begin() + static_cast<std::ptrdiff_t>(total));
            std::copy_n(cloud_scanner.intensity.begin() + static_cast<std::ptrdiff_t>(from), returns[r],
                        cloud_scanner.intensity.begin() + static_cast<std::ptrdiff_t>(total));
          }
          total += returns[r];
        }
      }
      const std::size_t end_row = std::min(rows, next_block * kRowsPerBlock);
      if (options.on_rows_done && end_row > first_row) {
        FinishedRows done;
        done.first_row = first_row;
        done.row_count = end_row - first_row;
        done.first_point = first_point;
        done.points = {cloud_scanner.points.data() + first_point, total - first_point};
        done.intensity = {cloud_scanner.intensity.data() + first_point, total - first_point};
        options.on_rows_done(done);
      }
    };
    parallel_for(blocks, options.threads, [&](std::size_t block) {
      RowSamples previous(cols), current(cols), next(cols);
      const std::size_t r0 = block * kRowsPerBlock, r1 = std::min(rows, r0 + kRowsPerBlock);
      cast_row(frame, (r0 + rows - 1) % rows, previous);
      cast_row(frame, r0, current);
      std::size_t block_mixed = 0;
      for (std::size_t r = r0; r < r1; ++r) {
        cast_row(frame, (r + 1) % rows, next);
        returns[r] = finish_row(r, {previous, current, next}, options.seed, cloud_scanner, block_mixed);
        std::swap(previous, current);
        std::swap(current, next);
        if (options.on_rays_done) options.on_rays_done(cols);
      }
      mixed.fetch_add(block_mixed, std::memory_order_relaxed);
      std::lock_guard lock(compact_mutex);
      block_done[block] = 1;
      if (block == next_block) compact_finished_blocks();
    });
    cloud_scanner.points.resize(total);
    cloud_scanner.intensity.resize(total);
    if (stats != nullptr) {
      stats->rays = rows * cols;
      stats->returns = total;
      stats->mixed_pixels = mixed.load();
      stats->seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start).count();
    }
    return cloud_scanner;
  }

 private:
  RTCRayHit make_ray(const Eigen::Vector3f& o, const Eigen::Vector3f& d) const {
    RTCRayHit rh;
    rh.ray.org_x = o.x();
    rh.ray.org_y = o.y();
    rh.ray.org_z = o.z();
    rh.ray.dir_x = d.x();
    rh.ray.dir_y = d.y();
    rh.ray.dir_z = d.z();
    rh.ray.tnear = kMinRange;
    rh.ray.tfar = static_cast<float>(scanner_.max_range);
    rh.ray.time = 0.0f;
    rh.ray.mask = 0xFFFFFFFFu;
    rh.ray.id = 0;
    rh.ray.flags = 0;
    rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
    rh.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
    return rh;
  }

  // Reflectivity times a Lambertian-like incidence term, with mild range fall-off.
  static float intensity_of(Material m, float cos_incidence, float r) {
    const float falloff = 1.0f / (1.0f + (r / 30.0f) * (r / 30.0f));
    return std::clamp(reflectivity(m) * (0.25f + 0.75f * cos_incidence) * falloff, 0.0f, 1.0f);
  }

  struct Frame {
    Eigen::Matrix3f R_world_scanner;
    Eigen::Vector3f origin_world;
  };
  // Noiseless range (kNoReturn for none), intensity and surface normal (scanner frame) of
  // every sample in one row.
  struct RowSamples {
    explicit RowSamples(std::size_t n) : range(n), intensity(n), normal_scanner(n, Eigen::Vector3f::UnitZ()) {}
    std::vector<float> range, intensity;
    std::vector<Eigen::Vector3f> normal_scanner;
  };

  void cast_row(const Frame& frame, std::size_t r, RowSamples& out) const {
    const double azimuth = static_cast<double>(r) * pattern_.horizontal_step_rad;
    const float ca = static_cast<float>(std::cos(azimuth)), sa = static_cast<float>(std::sin(azimuth));
    RTCIntersectContext context;
    rtcInitIntersectContext(&context);
    context.flags = RTC_INTERSECT_CONTEXT_FLAG_COHERENT;
    for (std::size_t c = 0; c < out.range.size(); ++c) {
      const auto ce = static_cast<float>(cos_elevation_[c]), se = static_cast<float>(sin_elevation_[c]);
      const Eigen::Vector3f d_world = frame.R_world_scanner * Eigen::Vector3f(ce * ca, ce * sa, se);
      RTCRayHit rh = make_ray(frame.origin_world, d_world);
      rtcIntersect1(scene_, &context, &rh);
      const bool hit = rh.hit.geomID != RTC_INVALID_GEOMETRY_ID;
      // The platform's deck, fixed to the head: a ring `depth` below the optical centre.
      if (scanner_.self_returns && se < 0.0f) {
        const SelfReturns& ring = *scanner_.self_returns;
        const float t = static_cast<float>(ring.depth) / -se;
        const float radius = t * ce;
        if (radius >= ring.inner_radius && radius <= ring.outer_radius && (!hit || t < rh.ray.tfar)) {
          out.range[c] = t;
          out.intensity[c] = intensity_of(Material::plastic, -se, t);
          out.normal_scanner[c] = Eigen::Vector3f::UnitZ();
          continue;
        }
      }
      if (!hit) {
        out.range[c] = kNoReturn;
        continue;
      }
      const Eigen::Vector3f ng(rh.hit.Ng_x, rh.hit.Ng_y, rh.hit.Ng_z);
      const float ng_norm = std::max(ng.norm(), 1e-20f);
      const float cos_incidence = std::abs(ng.dot(d_world)) / ng_norm;
      const auto material = static_cast<Material>(materials_[rh.hit.primID]);
      float range = rh.ray.tfar;
      if (scanner_.wall_bow > 0.0 && std::abs(ng.z()) < 0.25f * ng_norm && (material == Material::plaster || material == Material::paint)) {
        // The surface stands off its plane by bow * f(p) towards the scanner: the ray meets it earlier.
        const Eigen::Vector3f p = frame.origin_world + range * d_world;
        range -= static_cast<float>(scanner_.wall_bow * wall_bow_shape(p)) / std::max(cos_incidence, 0.2f);
      }
      out.range[c] = range;
      out.intensity[c] = intensity_of(material, cos_incidence, range);
      out.normal_scanner[c] = frame.R_world_scanner.transpose() * (ng / ng_norm);
    }
  }

  // The unit ray of column c in a row whose azimuth has cosine ca and sine sa (scanner frame).
  Eigen::Vector3f direction(float ca, float sa, std::size_t c) const {
    const auto ce = static_cast<float>(cos_elevation_[c]), se = static_cast<float>(sin_elevation_[c]);
    return {ce * ca, ce * sa, se};
  }

  // A smooth bulge of amplitude 1 over walls: waves of a few metres along and up the wall.
  static double wall_bow_shape(const Eigen::Vector3f& p) {
    constexpr double kTwoPi = 6.283185307179586;
    return std::sin(kTwoPi * (p.x() + 0.6 * p.y()) / 3.1 + 0.4) * std::cos(kTwoPi * p.z() / 6.0 + 0.3);
  }

  // Noise and mixed pixels for row r, written to its slot of the output; one random stream
  // per row so that results do not depend on threads. Returns the number of returns.
  struct RowWithNeighbours {
    const RowSamples& previous;
    const RowSamples& row;
    const RowSamples& next;
  };
  std::size_t finish_row(std::size_t r, const RowWithNeighbours& rows, std::uint64_t seed, PointCloud& out, std::size_t& mixed) const {
    const RowSamples& row = rows.row;
    Rng rng(derive_seed(seed, r));
    const std::size_t cols = row.range.size();
    const double azimuth = static_cast<double>(r) * pattern_.horizontal_step_rad;
    const float ca = static_cast<float>(std::cos(azimuth)), sa = static_cast<float>(std::sin(azimuth));
    const double step = pattern_.horizontal_step_rad;
    const float ca_previous = static_cast<float>(std::cos(azimuth - step)), sa_previous = static_cast<float>(std::sin(azimuth - step));
    const float ca_next = static_cast<float>(std::cos(azimuth + step)), sa_next = static_cast<float>(std::sin(azimuth + step));
    Eigen::Vector3f* points = out.points.data() + r * cols;
    float* intensity = out.intensity.data() + r * cols;
    std::size_t n = 0;
    for (std::size_t c = 0; c < cols; ++c) {
      float rho = row.range[c];
      if (rho == kNoReturn) continue;
      if (scanner_.mixed_pixels) {
        // The beam straddles a depth edge: the return mixes the near and the far surface. The
        // footprint overlaps the edge whichever side the far surface lies on, so all four
        // grid neighbours count (real mixed pixels fringe both silhouettes of an object).
        const Eigen::Vector3f p = rho * direction(ca, sa, c);
        const Eigen::Vector3f& normal = row.normal_scanner[c];
        float far = kNoReturn;
        const auto consider = [&](const RowSamples& samples, std::size_t k, float ck, float sk) {
          const float range = samples.range[k];
          if (range == kNoReturn || range <= rho) return;
          const Eigen::Vector3f q = range * direction(ck, sk, k);
          if (std::abs(normal.dot(q - p)) > kEdgeJump) far = std::max(far, range);
        };
        if (c > 0) consider(row, c - 1, ca, sa);
        if (c + 1 < cols) consider(row, c + 1, ca, sa);
        consider(rows.previous, c, ca_previous, sa_previous);
        consider(rows.next, c, ca_next, sa_next);
        if (far != kNoReturn && rng.uniform() < kMixedPixelProbability) {
          rho += static_cast<float>(rng.uniform()) * (far - rho);
          ++mixed;
        }
      }
      // Dark or grazing returns are lost (only drawn when the profile has dropouts).
      if (scanner_.dropout_probability > 0.0 && row.intensity[c] < scanner_.dropout_intensity &&
          rng.uniform() < scanner_.dropout_probability) {
        continue;
      }
      const double sigma = scanner_.range_noise + scanner_.range_noise_per_m * rho;
      rho += static_cast<float>(sigma * rng.normal());
      if (rho < kMinRange || rho > scanner_.max_range) continue;
      points[n] = rho * direction(ca, sa, c);
      intensity[n] = std::clamp(row.intensity[c] + static_cast<float>(0.01 * rng.normal()), 0.0f, 1.0f);
      ++n;
    }
    return n;
  }

  static void parallel_for(std::size_t count, int requested_threads, const std::function<void(std::size_t)>& fn) {
    const int hw = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
    const int threads = std::clamp(requested_threads > 0 ? requested_threads : hw, 1, static_cast<int>(std::max<std::size_t>(count, 1)));
    std::atomic<std::size_t> next{0};
    const auto work = [&] {
      for (std::size_t i = next.fetch_add(1); i < count; i = next.fetch_add(1)) fn(i);
    };
    std::vector<std::thread> pool;
    for (int t = 1; t < threads; ++t) pool.emplace_back(work);
    work();
    for (auto& t : pool) t.join();
  }

  RTCDevice device_;
  RTCScene scene_;
  std::vector<std::uint8_t> materials_;
  ScannerModel scanner_;
  ScanPattern pattern_;
  std::vector<double> cos_elevation_, sin_elevation_;
};

}  // namespace

Result<ScanPattern> make_scan_pattern(const ScannerModel& s) {
  if (!(s.horizontal_step_deg > 0) || !(s.vertical_step_deg > 0) || !(s.vertical_fov_min_deg < s.vertical_fov_max_deg)) {
    return make_error(Errc::invalid_argument, "scanner program: steps must be positive and the vertical field of view min < max");
  }
  ScanPattern p;
  p.rows = static_cast<int>(std::lround(360.0 / s.horizontal_step_deg));
  p.cols = static_cast<int>(std::floor((s.vertical_fov_max_deg - s.vertical_fov_min_deg) / s.vertical_step_deg + 1e-9)) + 1;
  p.horizontal_step_rad = deg_to_rad(360.0 / p.rows);
  p.vertical_step_rad = deg_to_rad(s.vertical_step_deg);
  p.elevation_min_rad = deg_to_rad(s.vertical_fov_min_deg);
  if (p.rays() > 200'000'000) return make_error(Errc::invalid_argument, "scanner program: more than 200 M rays per scan");
  return p;
}

Result<std::unique_ptr<TlsSimulator>> TlsSimulator::create(const TriangleMesh& mesh, const ScannerModel& scanner) {
  auto pattern = make_scan_pattern(scanner);
  if (!pattern) return std::move(pattern).error();
  if (mesh.empty()) return make_error(Errc::invalid_argument, "TLS simulator: the scene mesh has no triangles");
  if (mesh.materials.size() != mesh.triangles.size()) {
    return make_error(Errc::invalid_argument, "TLS simulator: the scene mesh needs one material per triangle");
  }
  RTCDevice device = rtcNewDevice(nullptr);
  if (device == nullptr) return make_error(Errc::io_error, "TLS simulator: Embree device creation failed");
  RTCScene scene = rtcNewScene(device);
  rtcSetSceneBuildQuality(scene, RTC_BUILD_QUALITY_HIGH);
  RTCGeometry geometry = rtcNewGeometry(device, RTC_GEOMETRY_TYPE_TRIANGLE);
  auto* vertices = static_cast<float*>(rtcSetNewGeometryBuffer(geometry, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3,
                                                               3 * sizeof(float), mesh.vertices.size()));
  auto* indices = static_cast<unsigned*>(rtcSetNewGeometryBuffer(geometry, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3,
                                                                 3 * sizeof(unsigned), mesh.triangles.size()));
  if (vertices == nullptr || indices == nullptr) {
    rtcReleaseGeometry(geometry);
    rtcReleaseScene(scene);
    rtcReleaseDevice(device);
    return make_error(Errc::io_error, "TLS simulator: Embree could not allocate the geometry buffers");
  }
  for (std::size_t i = 0; i < mesh.vertices.size(); ++i) std::memcpy(vertices + 3 * i, mesh.vertices[i].data(), 3 * sizeof(float));
  for (std::size_t i = 0; i < mesh.triangles.size(); ++i) {
    for (int k = 0; k < 3; ++k) indices[3 * i + static_cast<std::size_t>(k)] = static_cast<unsigned>(mesh.triangles[i][k]);
  }
  rtcCommitGeometry(geometry);
  rtcAttachGeometry(scene, geometry);
  rtcReleaseGeometry(geometry);
  rtcCommitScene(scene);
  if (rtcGetDeviceError(device) != RTC_ERROR_NONE) {
    rtcReleaseScene(scene);
    rtcReleaseDevice(device);
    return make_error(Errc::io_error, "TLS simulator: Embree failed to build the scene");
  }
  return std::unique_ptr<TlsSimulator>(new EmbreeTls(device, scene, mesh.materials, scanner, pattern.value()));
}

}  // namespace tlsbim::sim
