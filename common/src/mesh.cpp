#include "tlsbim/common/mesh.hpp"

#include <cmath>
#include <cstring>
#include <sstream>

#include "tlsbim/common/file_io.hpp"

namespace tlsbim {

void TriangleMesh::add_triangle(const Eigen::Vector3f& a, const Eigen::Vector3f& b, const Eigen::Vector3f& c,
                                std::uint8_t material) {
  const int base = static_cast<int>(vertices.size());
  vertices.push_back(a);
  vertices.push_back(b);
  vertices.push_back(c);
  triangles.emplace_back(base, base + 1, base + 2);
  materials.push_back(material);
}

void TriangleMesh::add_quad(const Eigen::Vector3f& a, const Eigen::Vector3f& b, const Eigen::Vector3f& c,
                            const Eigen::Vector3f& d, std::uint8_t material) {
  const int base = static_cast<int>(vertices.size());
  vertices.push_back(a);
  vertices.push_back(b);
  vertices.push_back(c);
  vertices.push_back(d);
  triangles.emplace_back(base, base + 1, base + 2);
  triangles.emplace_back(base, base + 2, base + 3);
  materials.push_back(material);
  materials.push_back(material);
}

void TriangleMesh::append(const TriangleMesh& other) { append(other, Eigen::Isometry3f::Identity()); }

void TriangleMesh::append(const TriangleMesh& other, const Eigen::Isometry3f& T_this_other) {
  const int base = static_cast<int>(vertices.size());
  vertices.reserve(vertices.size() + other.vertices.size());
  for (const auto& v : other.vertices) vertices.push_back(T_this_other * v);
  for (const auto& t : other.triangles) triangles.push_back(t + Eigen::Vector3i::Constant(base));
  materials.insert(materials.end(), other.materials.begin(), other.materials.end());
}

TriangleMesh make_box(const Eigen::Vector3f& lo, const Eigen::Vector3f& hi, std::uint8_t material) {
  TriangleMesh m;
  const auto v = [&](int ix, int iy, int iz) {
    return Eigen::Vector3f(ix ? hi.x() : lo.x(), iy ? hi.y() : lo.y(), iz ? hi.z() : lo.z());
  };
  m.add_quad(v(0, 0, 0), v(0, 1, 0), v(1, 1, 0), v(1, 0, 0), material);  // bottom, -z
  m.add_quad(v(0, 0, 1), v(1, 0, 1), v(1, 1, 1), v(0, 1, 1), material);  // top, +z
  m.add_quad(v(0, 0, 0), v(1, 0, 0), v(1, 0, 1), v(0, 0, 1), material);  // -y
  m.add_quad(v(1, 1, 0), v(0, 1, 0), v(0, 1, 1), v(1, 1, 1), material);  // +y
  m.add_quad(v(0, 1, 0), v(0, 0, 0), v(0, 0, 1), v(0, 1, 1), material);  // -x
  m.add_quad(v(1, 0, 0), v(1, 1, 0), v(1, 1, 1), v(1, 0, 1), material);  // +x
  return m;
}

TriangleMesh make_cylinder(float cx, float cy, float radius, float z0, float z1, int segments,
                           std::uint8_t material, bool closed_bottom, bool closed_top) {
  TriangleMesh m;
  const auto at = [&](int i, float z) {
    const double a = 2.0 * M_PI * static_cast<double>(i % segments) / segments;
    return Eigen::Vector3f(cx + radius * static_cast<float>(std::cos(a)), cy + radius * static_cast<float>(std::sin(a)), z);
  };
  const Eigen::Vector3f bottom_centre(cx, cy, z0), top_centre(cx, cy, z1);
  for (int i = 0; i < segments; ++i) {
    m.add_quad(at(i, z0), at(i + 1, z0), at(i + 1, z1), at(i, z1), material);
    if (closed_bottom) m.add_triangle(bottom_centre, at(i + 1, z0), at(i, z0), material);
    if (closed_top) m.add_triangle(top_centre, at(i, z1), at(i + 1, z1), material);
  }
  return m;
}

float surface_area(const TriangleMesh& mesh) {
  double area = 0.0;
  for (const auto& t : mesh.triangles) {
    const Eigen::Vector3f& a = mesh.vertices[static_cast<std::size_t>(t[0])];
    const Eigen::Vector3f& b = mesh.vertices[static_cast<std::size_t>(t[1])];
    const Eigen::Vector3f& c = mesh.vertices[static_cast<std::size_t>(t[2])];
    area += 0.5 * static_cast<double>((b - a).cross(c - a).norm());
  }
  return static_cast<float>(area);
}

Status write_ply(const std::filesystem::path& path, const TriangleMesh& mesh) {
  std::ostringstream out;
  out << "ply\nformat binary_little_endian 1.0\ncomment tlsbim mesh\n"
      << "element vertex " << mesh.vertices.size() << "\nproperty float x\nproperty float y\nproperty float z\n"
      << "element face " << mesh.triangles.size() << "\nproperty list uchar int vertex_indices\n"
      << "property uchar material\nend_header\n";
  std::string bytes = out.str();
  bytes.reserve(bytes.size() + mesh.vertices.size() * 12 + mesh.triangles.size() * 14);
  const auto put = [&](const void* p, std::size_t n) { bytes.append(static_cast<const char*>(p), n); };
  for (const auto& v : mesh.vertices) put(v.data(), 12);
  for (std::size_t i = 0; i < mesh.triangles.size(); ++i) {
    const std::uint8_t three = 3;
    put(&three, 1);
    put(mesh.triangles[i].data(), 12);
    const std::uint8_t material = i < mesh.materials.size() ? mesh.materials[i] : 0;
    put(&material, 1);
  }
  return write_file_atomically(path, bytes);
}

Status write_obj(const std::filesystem::path& path, const TriangleMesh& mesh) {
  std::ostringstream out;
  out << "# tlsbim mesh: " << mesh.vertices.size() << " vertices, " << mesh.triangles.size() << " triangles\n";
  for (const auto& v : mesh.vertices) out << "v " << v.x() << ' ' << v.y() << ' ' << v.z() << '\n';
  for (const auto& t : mesh.triangles) out << "f " << t[0] + 1 << ' ' << t[1] + 1 << ' ' << t[2] + 1 << '\n';
  return write_file_atomically(path, out.str());
}

}  // namespace tlsbim
