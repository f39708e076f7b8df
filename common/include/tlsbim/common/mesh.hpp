// Triangle meshes with a material id per triangle: scene geometry, furniture models and
// model exports all use this one type.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <filesystem>
#include <vector>

#include "tlsbim/common/error.hpp"

namespace tlsbim {

struct TriangleMesh {
  std::vector<Eigen::Vector3f> vertices;
  std::vector<Eigen::Vector3i> triangles;  // indices into vertices, counter-clockwise seen from outside
  std::vector<std::uint8_t> materials;     // one per triangle

  std::size_t triangle_count() const noexcept { return triangles.size(); }
  bool empty() const noexcept { return triangles.empty(); }

  void add_triangle(const Eigen::Vector3f& a, const Eigen::Vector3f& b, const Eigen::Vector3f& c,
                    std::uint8_t material);
  // Quad a-b-c-d (counter-clockwise seen from the side the normal points to) as two triangles.
  void add_quad(const Eigen::Vector3f& a, const Eigen::Vector3f& b, const Eigen::Vector3f& c,
                const Eigen::Vector3f& d, std::uint8_t material);
  void append(const TriangleMesh& other);
  void append(const TriangleMesh& other, const Eigen::Isometry3f& T_this_other);
};

// Axis-aligned box [min, max] with outward-facing triangles.
TriangleMesh make_box(const Eigen::Vector3f& min, const Eigen::Vector3f& max, std::uint8_t material);

// Closed vertical cylinder (or prism) with `segments` sides around (cx, cy), z in [z0, z1].
TriangleMesh make_cylinder(float cx, float cy, float radius, float z0, float z1, int segments,
                           std::uint8_t material, bool closed_bottom = true, bool closed_top = true);

float surface_area(const TriangleMesh& mesh);

Status write_ply(const std::filesystem::path& path, const TriangleMesh& mesh);  // binary little-endian
Status write_obj(const std::filesystem::path& path, const TriangleMesh& mesh);

}  // namespace tlsbim
