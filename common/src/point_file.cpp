// Scan files by format: detection, PLY, PTX and XYZ here; PCD in pcd_io.cpp, E57 in
// e57_reader.cpp.
#include "tlsbim/common/point_file.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstring>
#include <fstream>
#include <sstream>

#include "tlsbim/common/e57_io.hpp"
#include "tlsbim/common/file_io.hpp"
#include "tlsbim/common/pcd_io.hpp"
#include "xyzi_records.hpp"

namespace tlsbim {
namespace {

constexpr std::uint64_t kMaxPoints = std::uint64_t{1} << 36;

std::string lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return s;
}

// Drops non-finite points (counted), scales to metres.
void finish_scan(FileScan& scan, double scale) {
  PointCloud kept;
  kept.reserve(scan.cloud_scan.size());
  for (std::size_t i = 0; i < scan.cloud_scan.size(); ++i) {
    const Eigen::Vector3f p = scan.cloud_scan.points[i] * static_cast<float>(scale);
    if (!p.allFinite()) {
      ++scan.non_finite;
      continue;
    }
    kept.push_back(p, scan.cloud_scan.intensity[i]);
  }
  scan.cloud_scan = std::move(kept);
  if (scan.T_world_scan) scan.T_world_scan->translation() *= scale;
}

// Intensity to [0, 1]: by `type_max` when the values were integers, else by their maximum
// when it exceeds 1.
void normalise_intensity(std::vector<float>& v, double type_max) {
  double scale = type_max;
  if (scale <= 0.0) {
    float m = 0.0f;
    for (float x : v) {
      if (std::isfinite(x)) m = std::max(m, x);
    }
    scale = m > 1.0f ? static_cast<double>(m) : 1.0;
  }
  for (float& x : v) x = std::isfinite(x) ? static_cast<float>(std::clamp(static_cast<double>(x) / scale, 0.0, 1.0)) : 0.5f;
}

// ---- PLY ----

struct PlyProperty {
  std::string name;
  std::string type;        // scalar type, or the list's item type
  std::string count_type;  // non-empty for a list
  std::size_t size = 0;
};

struct PlyElement {
  std::string name;
  std::uint64_t count = 0;
  std::vector<PlyProperty> properties;
};

std::size_t ply_type_size(const std::string& t) {
  if (t == "char" || t == "uchar" || t == "int8" || t == "uint8") return 1;
  if (t == "short" || t == "ushort" || t == "int16" || t == "uint16") return 2;
  if (t == "int" || t == "uint" || t == "int32" || t == "uint32" || t == "float" || t == "float32") return 4;
  if (t == "double" || t == "float64") return 8;
  return 0;
}

bool ply_is_float(const std::string& t) { return t == "float" || t == "float32" || t == "double" || t == "float64"; }
bool ply_is_signed(const std::string& t) { return t == "char" || t == "int8" || t == "short" || t == "int16" || t == "int" || t == "int32"; }

double ply_type_max(const std::string& t) {
  if (ply_is_float(t)) return 0.0;
  const int bits = static_cast<int>(8 * ply_type_size(t)) - (ply_is_signed(t) ? 1 : 0);
  return std::ldexp(1.0, bits) - 1.0;
}

double ply_value(const std::uint8_t* p, const std::string& t, std::size_t size, bool big_endian) {
  std::uint8_t b[8];
  for (std::size_t i = 0; i < size; ++i) b[i] = big_endian ? p[size - 1 - i] : p[i];
  if (t == "float" || t == "float32") {
    float v;
    std::memcpy(&v, b, 4);
    return static_cast<double>(v);
  }
  if (t == "double" || t == "float64") {
    double v;
    std::memcpy(&v, b, 8);
    return v;
  }
  std::uint64_t u = 0;
  std::memcpy(&u, b, size);
  if (ply_is_signed(t)) {
    const int shift = static_cast<int>(64 - 8 * size);
    return static_cast<double>(static_cast<std::int64_t>(u << shift) >> shift);
  }
  return static_cast<double>(u);
}

}  // namespace

Result<FileScan> read_ply(const std::filesystem::path& path) {
  const std::string name = path.string();
  std::ifstream in;
  auto opened = open_input(path, in);
  if (!opened) return opened.error();
  const std::uint64_t file_size = *opened;
  std::string line;
  std::size_t header_bytes = 0, number = 0;
  auto next_line = [&]() -> bool {
    if (!std::getline(in, line)) return false;
    ++number;
    header_bytes += line.size() + 1;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    return true;
  };
  if (!next_line() || line != "ply") return make_error(Errc::parse_error, name + ": not a PLY file (its first line is not 'ply')");
  std::string format;
  std::vector<PlyElement> elements;
  bool ended = false;
  while (!ended) {
    if (header_bytes > 65536) return make_error(Errc::parse_error, name + ": no end_header in the first 64 KiB");
    if (!next_line()) return make_error(Errc::parse_error, name + ": the PLY header ends without end_header: truncated");
    std::istringstream words(line);
    std::string key;
    words >> key;
    const std::string where = name + ": PLY header line " + std::to_string(number);
    if (key == "end_header") {
      ended = true;
    } else if (key == "format") {
      std::string version;
      words >> format >> version;
      if (format != "ascii" && format != "binary_little_endian" && format != "binary_big_endian") {
        return make_error(Errc::parse_error, where + ": format '" + printable(format) + "' is not ascii, binary_little_endian or binary_big_endian");
      }
    } else if (key == "comment" || key == "obj_info" || key.empty()) {
    } else if (key == "element") {
      PlyElement e;
      std::string count;
      words >> e.name >> count;
      e.name = printable(e.name, 40);
      if (e.name.empty() || count.empty() || !std::all_of(count.begin(), count.end(), [](unsigned char c) { return std::isdigit(c); }) || count.size() > 12) {
        return make_error(Errc::parse_error, where + ": 'element NAME COUNT' expected, got '" + printable(line) + "'");
      }
      e.count = std::stoull(count);
      if (e.count > kMaxPoints) return make_error(Errc::parse_error, where + ": element " + e.name + " count " + count + " is implausible");
      elements.push_back(e);
    } else if (key == "property") {
      if (elements.empty()) return make_error(Errc::parse_error, where + ": a property before any element");
      PlyProperty p;
      std::string type;
      words >> type;
      if (type == "list") {
        words >> p.count_type >> p.type >> p.name;
        p.name = printable(p.name, 40);
        if (ply_type_size(p.count_type) == 0 || ply_is_float(p.count_type) || ply_type_size(p.type) == 0 || p.name.empty()) {
          return make_error(Errc::parse_error, where + ": cannot read property '" + printable(line) + "' (a list needs an integer count type and a known item type)");
        }
      } else {
        p.type = type;
        words >> p.name;
        p.name = printable(p.name, 40);
        if (ply_type_size(p.type) == 0 || p.name.empty()) return make_error(Errc::parse_error, where + ": cannot read property '" + printable(line) + "' (unknown type)");
      }
      p.size = ply_type_size(p.type);
      elements.back().properties.push_back(p);
    } else {
      return make_error(Errc::parse_error, where + ": unknown PLY header keyword '" + printable(key) + "'");
    }
  }
  if (format.empty()) return make_error(Errc::parse_error, name + ": the PLY header has no format line");
  const auto vertex_it = std::find_if(elements.begin(), elements.end(), [](const PlyElement& e) { return e.name == "vertex"; });
  if (vertex_it == elements.end()) return make_error(Errc::invalid_data, name + ": the PLY file has no vertex element");
  const PlyElement& vertex = *vertex_it;
  if (vertex.count == 0) return make_error(Errc::invalid_data, name + ": the PLY file holds no points (element vertex 0)");
  auto prop = [&](std::initializer_list<const char*> names) -> int {
    for (const char* n : names) {
      for (std::size_t i = 0; i < vertex.properties.size(); ++i) {
        if (vertex.properties[i].name == n) return static_cast<int>(i);
      }
    }
    return -1;
  };
  const int ix = prop({"x"}), iy = prop({"y"}), iz = prop({"z"});
  if (ix < 0 || iy < 0 || iz < 0) return make_error(Errc::invalid_data, name + ": the PLY vertex element has no x, y and z properties");
  for (const auto& p : vertex.properties) {
    if (!p.count_type.empty()) return make_error(Errc::invalid_data, name + ": PLY vertex property '" + p.name + "' is a list; a point cloud's vertices hold scalars");
  }
  const int ii = prop({"intensity", "scalar_intensity", "scalar_Intensity", "Intensity"});
  const int ir = prop({"red", "r", "diffuse_red"}), ig = prop({"green", "g", "diffuse_green"}), ib = prop({"blue", "b", "diffuse_blue"});
  const bool grey = ii < 0 && ir >= 0 && ig >= 0 && ib >= 0;
  const bool binary = format != "ascii", big = format == "binary_big_endian";
  std::size_t record = 0;
  std::vector<std::size_t> offset(vertex.properties.size());
  for (std::size_t i = 0; i < vertex.properties.size(); ++i) {
    offset[i] = record;
    record += vertex.properties[i].size;
  }

  // Skip the elements before the vertices. In a binary file each record takes at least its
  // scalars and its lists' counts: a header promising more of them than the file holds is
  // refused before the loop (a count of 2^60 records of nothing would never end).
  for (auto e = elements.begin(); e != vertex_it; ++e) {
    if (binary) {
      std::uint64_t least = 0;
      bool lists = false;
      for (const auto& p : e->properties) {
        lists = lists || !p.count_type.empty();
        least += p.count_type.empty() ? p.size : ply_type_size(p.count_type);
      }
      if (least == 0) continue;  // records of no bytes
      const auto here = static_cast<std::uint64_t>(in.tellg());
      if (here > file_size || (file_size - here) / least < e->count) {
        return make_error(Errc::invalid_data, name + ": the PLY header promises " + std::to_string(e->count) + " records of element " +
                                                  printable(e->name) + ", more than the file holds: truncated");
      }
      if (!lists) {
        in.seekg(static_cast<std::streamoff>(e->count * least), std::ios::cur);
        continue;
      }
    }
    for (std::uint64_t k = 0; k < e->count; ++k) {
      if (!binary) {
        if (!std::getline(in, line)) return make_error(Errc::invalid_data, name + ": PLY element " + e->name + " ends early: truncated");
        continue;
      }
      for (const auto& p : e->properties) {
        std::uint64_t items = 1;
        if (!p.count_type.empty()) {
          std::uint8_t b[8];
          const std::size_t cs = ply_type_size(p.count_type);
          if (!in.read(reinterpret_cast<char*>(b), static_cast<std::streamsize>(cs))) return make_error(Errc::invalid_data, name + ": PLY element " + e->name + " ends early: truncated");
          const double c = ply_value(b, p.count_type, cs, big);
          if (c < 0) return make_error(Errc::invalid_data, name + ": PLY element " + e->name + " has a negative list length");
          items = static_cast<std::uint64_t>(c);
        }
        in.seekg(static_cast<std::streamoff>(items * p.size), std::ios::cur);
        if (!in) return make_error(Errc::invalid_data, name + ": PLY element " + e->name + " ends early: truncated");
      }
    }
  }
  const std::size_t n = static_cast<std::size_t>(vertex.count);
  if (binary) {
    const auto here = static_cast<std::uint64_t>(in.tellg());
    if (here > file_size || (file_size - here) / record < vertex.count) {
      return make_error(Errc::invalid_data, name + ": the PLY header promises " + std::to_string(vertex.count) + " vertices of " + std::to_string(record) +
                                                " bytes, the file holds " + std::to_string(file_size - std::min<std::uint64_t>(here, file_size)) + " bytes of them: truncated");
    }
  } else if (n > file_size / 6) {
    return make_error(Errc::invalid_data, name + ": the PLY header promises " + std::to_string(n) + " vertices, more than the file can hold: truncated");
  }
  FileScan scan;
  scan.records = vertex.count;
  scan.cloud_scan.points.resize(n);
  scan.cloud_scan.intensity.resize(n);
  std::vector<double> values(vertex.properties.size());
  constexpr std::size_t kChunk = 1 << 15;
  std::vector<std::uint8_t> bytes;
  for (std::size_t k = 0; k < n; ++k) {
    if (binary) {
      if (k % kChunk == 0) {
        bytes.resize(std::min(kChunk, n - k) * record);
        if (!in.read(reinterpret_cast<char*>(bytes.data()), static_cast<std::streamsize>(bytes.size()))) {
          return make_error(Errc::invalid_data, name + ": PLY vertex data ends at vertex " + std::to_string(k) + ": truncated");
        }
      }
      const std::uint8_t* r = bytes.data() + (k % kChunk) * record;
      for (std::size_t i = 0; i < values.size(); ++i) values[i] = ply_value(r + offset[i], vertex.properties[i].type, vertex.properties[i].size, big);
    } else {
      do {
        if (!std::getline(in, line)) {
          return make_error(Errc::invalid_data, name + ": the PLY file holds " + std::to_string(k) + " of the " + std::to_string(n) + " vertices its header promises: truncated");
        }
      } while (line.empty() || line == "\r");
      const char* p = line.c_str();
      for (std::size_t i = 0; i < values.size(); ++i) {
        char* end = nullptr;
        values[i] = std::strtod(p, &end);
        if (end == p) {
          return make_error(Errc::parse_error, name + ": PLY vertex " + std::to_string(k) + " has no value for property '" + vertex.properties[i].name + "'");
        }
        p = end;
      }
    }
    scan.cloud_scan.points[k] = Eigen::Vector3d(values[static_cast<std::size_t>(ix)], values[static_cast<std::size_t>(iy)], values[static_cast<std::size_t>(iz)]).cast<float>();
    float v = 0.5f;
    if (ii >= 0) {
      v = static_cast<float>(values[static_cast<std::size_t>(ii)]);
    } else if (grey) {
      const double m = ply_type_max(vertex.properties[static_cast<std::size_t>(ir)].type);
      v = static_cast<float>((values[static_cast<std::size_t>(ir)] + values[static_cast<std::size_t>(ig)] + values[static_cast<std::size_t>(ib)]) /
                             (3.0 * (m > 0.0 ? m : 1.0)));
    }
    scan.cloud_scan.intensity[k] = v;
  }
  if (ii >= 0) normalise_intensity(scan.cloud_scan.intensity, ply_type_max(vertex.properties[static_cast<std::size_t>(ii)].type));
  return scan;
}

Status write_ply(const std::filesystem::path& path, const PointCloud& cloud) {
  if (!is_consistent(cloud)) return make_error(Errc::invalid_argument, path.string() + ": point cloud arrays have inconsistent lengths");
  if (cloud.empty()) return make_error(Errc::invalid_argument, path.string() + ": refusing to write an empty point cloud");
  const std::filesystem::path tmp = temporary_name(path);
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) return make_error(Errc::io_error, path.string() + ": cannot create " + tmp.string());
    out << "ply\nformat binary_little_endian 1.0\ncomment tlsbim\nelement vertex " << cloud.size()
        << "\nproperty float x\nproperty float y\nproperty float z\nproperty float intensity\nend_header\n";
    write_xyzi_records(cloud, [&](const float* records, std::size_t m) {
      out.write(reinterpret_cast<const char*>(records), static_cast<std::streamsize>(4 * m * sizeof(float)));
      return static_cast<bool>(out);
    });
    out.flush();
    if (!out) {
      out.close();
      std::filesystem::remove(tmp);
      return make_error(Errc::io_error, path.string() + ": write failed (disk full?)");
    }
  }
  return commit_file(tmp, path);
}

namespace {

// ---- PTX (Leica): per scan cols, rows, the scanner's position and axes, a 4x4 registration
// matrix (row vectors: p_world = [p 1] M), then rows x cols lines "x y z i [r g b]" in the
// scanner frame; 0 0 0 marks a missing return. ----

bool numbers_of(const std::string& line, std::vector<double>& out) {
  out.clear();
  const char* p = line.c_str();
  for (;;) {
    while (*p == ' ' || *p == '\t' || *p == '\r') ++p;
    if (*p == '\0') return true;
    char* end = nullptr;
    const double v = std::strtod(p, &end);
    if (end == p) return false;
    out.push_back(v);
    p = end;
  }
}

Status read_ptx(const std::filesystem::path& path, const PointFileOptions& options, const std::function<Status(FileScan&&)>& each) {
  const std::string name = path.string();
  std::ifstream in;
  auto opened = open_input(path, in);
  if (!opened) return opened.error();
  const std::uint64_t file_size = *opened;
  std::string line;
  std::size_t number = 0;
  std::vector<double> v;
  auto next = [&]() -> bool {
    while (std::getline(in, line)) {
      ++number;
      if (line.find_first_not_of(" \t\r") != std::string::npos) return true;
    }
    return false;
  };
  for (std::size_t scan_index = 0;; ++scan_index) {
    if (!next()) {
      if (scan_index == 0) return make_error(Errc::invalid_data, name + ": empty PTX file");
      return {};
    }
    const std::string where = name + ": PTX scan " + std::to_string(scan_index);
    std::uint64_t dims[2];
    for (int d = 0; d < 2; ++d) {
      if (d == 1 && !next()) return make_error(Errc::invalid_data, where + ": the header ends early: truncated");
      if (!numbers_of(line, v) || v.size() != 1 || !(v[0] >= 0) || v[0] != std::floor(v[0]) || v[0] > 1e9) {
        return make_error(Errc::parse_error, where + ", line " + std::to_string(number) + ": '" + printable(line) + "' is not the scan's " +
                                                 (d == 0 ? "column" : "row") + " count: not a PTX file");
      }
      dims[d] = static_cast<std::uint64_t>(v[0]);
    }
    const std::uint64_t records = dims[0] * dims[1];
    if (records == 0) return make_error(Errc::invalid_data, where + ": holds no points (" + std::to_string(dims[0]) + " x " + std::to_string(dims[1]) + ")");
    if (records > file_size / 8) return make_error(Errc::invalid_data, where + ": promises " + std::to_string(records) + " points, more than the file can hold: truncated");
    for (int r = 0; r < 4; ++r) {
      if (!next() || !numbers_of(line, v) || v.size() != 3) {
        return make_error(Errc::parse_error, where + ", line " + std::to_string(number) + ": the scanner position and axes need 3 numbers per line");
      }
    }
    Eigen::Matrix4d M;
    for (int r = 0; r < 4; ++r) {
      if (!next() || !numbers_of(line, v) || v.size() != 4) {
        return make_error(Errc::parse_error, where + ", line " + std::to_string(number) + ": the registration matrix needs 4 numbers per line");
      }
      for (int c = 0; c < 4; ++c) M(r, c) = v[static_cast<std::size_t>(c)];
    }
    Pose T = Pose::Identity();
    T.linear() = M.topLeftCorner<3, 3>().transpose();
    T.translation() = M.block<1, 3>(3, 0).transpose();
    const double orthogonality = (T.linear() * T.linear().transpose() - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff();
    if (!M.allFinite() || orthogonality > 1e-4 || T.linear().determinant() < 0.0 || M.block<3, 1>(0, 3).cwiseAbs().maxCoeff() > 1e-9 ||
        std::abs(M(3, 3) - 1.0) > 1e-9) {
      return make_error(Errc::invalid_data, where + ": its registration matrix is not a rigid transform (rotation off by " + std::to_string(orthogonality) + ")");
    }
    FileScan scan;
    scan.label = "scan " + std::to_string(scan_index);
    scan.T_world_scan = T;
    scan.records = records;
    scan.cloud_scan.reserve(static_cast<std::size_t>(records));
    for (std::uint64_t k = 0; k < records; ++k) {
      if (!next()) return make_error(Errc::invalid_data, where + ": holds " + std::to_string(k) + " of its " + std::to_string(records) + " points: truncated");
      if (!numbers_of(line, v) || v.size() < 3) {
        return make_error(Errc::parse_error, where + ", line " + std::to_string(number) + ": '" + printable(line) + "' is not a point (x y z intensity)");
      }
      if (v[0] == 0.0 && v[1] == 0.0 && v[2] == 0.0) {
        ++scan.invalid;
        continue;
      }
      scan.cloud_scan.push_back(Eigen::Vector3d(v[0], v[1], v[2]).cast<float>(), v.size() > 3 ? static_cast<float>(v[3]) : 0.5f);
    }
    normalise_intensity(scan.cloud_scan.intensity, 0.0);
    finish_scan(scan, options.scale_to_m);
    if (Status s = each(std::move(scan)); !s) return s;
  }
}

// ---- XYZ / TXT: columns x y z [intensity] [r g b], separated by blanks, commas or
// semicolons; '#' and '//' lines are comments; a first line of names is a header. ----

void split_columns(const std::string& line, std::vector<std::string>& out) {
  out.clear();
  std::string cur;
  for (char c : line) {
    if (c == ' ' || c == '\t' || c == ',' || c == ';' || c == '\r') {
      if (!cur.empty()) out.push_back(cur);
      cur.clear();
    } else {
      cur += c;
    }
  }
  if (!cur.empty()) out.push_back(cur);
}

Result<FileScan> read_xyz(const std::filesystem::path& path) {
  const std::string name = path.string();
  std::ifstream in(path, std::ios::binary);
  if (!in) return make_error(Errc::not_found, name + ": cannot open");
  std::string line;
  std::vector<std::string> cols;
  std::vector<std::string> header;
  std::size_t number = 0, width = 0;
  int ii = -1, ir = -1, ig = -1, ib = -1;
  FileScan scan;
  while (std::getline(in, line)) {
    ++number;
    split_columns(line, cols);
    if (cols.empty() || cols[0][0] == '#' || cols[0].rfind("//", 0) == 0) continue;
    std::vector<double> v(cols.size());
    bool numeric = true;
    for (std::size_t i = 0; i < cols.size() && numeric; ++i) {
      char* end = nullptr;
      v[i] = std::strtod(cols[i].c_str(), &end);
      numeric = end != cols[i].c_str() && *end == '\0';
    }
    if (!numeric) {
      if (width == 0 && header.empty()) {
        header = cols;
        continue;
      }
      return make_error(Errc::parse_error, name + ", line " + std::to_string(number) + ": '" + printable(line) + "' is not a row of numbers");
    }
    if (width == 0) {
      width = cols.size();
      if (width < 3) return make_error(Errc::parse_error, name + ", line " + std::to_string(number) + ": " + std::to_string(width) + " columns; x y z needs 3");
      if (!header.empty()) {
        if (header.size() != width) return make_error(Errc::parse_error, name + ": the header names " + std::to_string(header.size()) + " columns, the rows have " + std::to_string(width));
        for (std::size_t i = 0; i < width; ++i) {
          const std::string h = lower(header[i]);
          if (h == "intensity" || h == "i" || h == "scalar_intensity") ii = static_cast<int>(i);
          if (h == "r" || h == "red") ir = static_cast<int>(i);
          if (h == "g" || h == "green") ig = static_cast<int>(i);
          if (h == "b" || h == "blue") ib = static_cast<int>(i);
        }
      } else if (width == 4 || width == 5) {
        ii = 3;
      } else if (width == 6) {
        ir = 3, ig = 4, ib = 5;
      } else if (width >= 7) {
        ii = 3, ir = 4, ig = 5, ib = 6;
      }
    }
    if (cols.size() != width) {
      return make_error(Errc::parse_error, name + ", line " + std::to_string(number) + ": " + std::to_string(cols.size()) + " columns, the first row had " + std::to_string(width));
    }
    float value = 0.5f;
    if (ii >= 0) {
      value = static_cast<float>(v[static_cast<std::size_t>(ii)]);
    } else if (ir >= 0 && ig >= 0 && ib >= 0) {
      value = static_cast<float>((v[static_cast<std::size_t>(ir)] + v[static_cast<std::size_t>(ig)] + v[static_cast<std::size_t>(ib)]) / (3.0 * 255.0));
    }
    scan.cloud_scan.push_back(Eigen::Vector3d(v[0], v[1], v[2]).cast<float>(), value);
    ++scan.records;
  }
  if (scan.records == 0) return make_error(Errc::invalid_data, name + ": no rows of points");
  if (ii >= 0) normalise_intensity(scan.cloud_scan.intensity, 0.0);
  return scan;
}

}  // namespace

const char* format_name(PointFormat format) {
  switch (format) {
    case PointFormat::pcd: return "PCD";
    case PointFormat::ply: return "PLY";
    case PointFormat::ptx: return "PTX";
    case PointFormat::xyz: return "XYZ";
    case PointFormat::e57: return "E57";
  }
  return "?";
}

Result<PointFormat> detect_point_format(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return make_error(Errc::not_found, path.string() + ": cannot open");
  char head[16] = {};
  in.read(head, sizeof head);
  const std::string start(head, static_cast<std::size_t>(in.gcount()));
  if (start.rfind("ASTM-E57", 0) == 0) return PointFormat::e57;
  if (start.rfind("ply\n", 0) == 0 || start.rfind("ply\r\n", 0) == 0) return PointFormat::ply;
  if (start.rfind("# .PCD", 0) == 0 || start.rfind("VERSION", 0) == 0 || start.rfind("FIELDS", 0) == 0) return PointFormat::pcd;
  const std::string ext = lower(path.extension().string());
  if (ext == ".pcd") return PointFormat::pcd;
  if (ext == ".ply") return PointFormat::ply;
  if (ext == ".ptx") return PointFormat::ptx;
  if (ext == ".e57") return PointFormat::e57;
  if (ext == ".xyz" || ext == ".txt" || ext == ".csv" || ext == ".pts") return PointFormat::xyz;
  return make_error(Errc::invalid_data, path.string() + ": unknown scan format (extension '" + printable(ext) +
                                            "'; PCD, PLY, PTX, XYZ/TXT and E57 are read)");
}

Status for_each_scan(const std::filesystem::path& path, const PointFileOptions& options, const std::function<Status(FileScan&&)>& each) {
  if (!(options.scale_to_m > 0.0) || !std::isfinite(options.scale_to_m)) return make_error(Errc::invalid_argument, path.string() + ": the unit scale must be positive");
  auto format = detect_point_format(path);
  if (!format) return format.error();
  switch (*format) {
    case PointFormat::pcd: {
      auto pcd = read_pcd_scan(path);
      if (!pcd) return pcd.error();
      FileScan scan;
      scan.records = pcd->cloud.size();
      scan.cloud_scan = std::move(pcd->cloud);
      scan.cloud_scan.normals.clear();
      scan.T_world_scan = pcd->T_viewpoint;
      finish_scan(scan, options.scale_to_m);
      return each(std::move(scan));
    }
    case PointFormat::ply:
    case PointFormat::xyz: {
      auto scan = *format == PointFormat::ply ? read_ply(path) : read_xyz(path);
      if (!scan) return scan.error();
      finish_scan(*scan, options.scale_to_m);
      return each(std::move(scan).value());
    }
    case PointFormat::ptx:
      return read_ptx(path, options, each);
    case PointFormat::e57: {
      auto reader = E57Reader::open(path);
      if (!reader) return reader.error();
      if (reader->scans().empty()) return make_error(Errc::invalid_data, path.string() + ": the E57 file holds no scans (data3D is empty)");
      E57ReadOptions o;
      o.scale_to_m = options.scale_to_m;
      for (std::size_t k = 0; k < reader->scans().size(); ++k) {
        const E57ScanInfo& info = reader->scans()[k];
        E57ScanCounts counts;
        auto cloud = reader->read_scan(k, o, &counts);
        if (!cloud) return cloud.error();
        FileScan scan;
        scan.label = "scan " + std::to_string(k) + " '" + info.name + "'";
        scan.cloud_scan = std::move(cloud).value();
        scan.records = counts.records;
        scan.invalid = counts.invalid;
        scan.non_finite = counts.non_finite;
        if (info.T_world_scan) {
          scan.T_world_scan = *info.T_world_scan;
          scan.T_world_scan->translation() *= options.scale_to_m;
        }
        if (Status s = each(std::move(scan)); !s) return s;
      }
      return {};
    }
  }
  return make_error(Errc::invalid_argument, path.string() + ": unknown format");
}

}  // namespace tlsbim
