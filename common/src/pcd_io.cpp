#include "tlsbim/common/pcd_io.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <fstream>
#include <map>
#include <sstream>

#include "tlsbim/common/file_io.hpp"
#include "xyzi_records.hpp"

namespace tlsbim {
namespace {

constexpr std::size_t kMaxHeaderBytes = 65536;
constexpr std::uint64_t kMaxPoints = std::uint64_t{1} << 36;
constexpr std::size_t kMaxRecordBytes = 1 << 20;

struct PcdField {
  std::string name;
  std::size_t size = 4;  // bytes per value
  char type = 'F';       // I, U or F
  std::size_t count = 1;
  std::size_t offset = 0;  // within a record (binary) or per-point stride within its block (compressed)
};

struct PcdHeader {
  std::vector<PcdField> fields;
  std::uint64_t width = 0, height = 1, points = 0;
  std::array<double, 7> viewpoint = {0, 0, 0, 1, 0, 0, 0};
  std::string data;
  std::size_t record = 0;        // bytes per point
  std::size_t header_bytes = 0;  // where the data begins
};

// A decimal number without sign, or an error naming the key.
Result<std::uint64_t> parse_count(const std::string& s, const std::string& where, std::uint64_t max) {
  if (s.empty() || s.size() > 15 || !std::all_of(s.begin(), s.end(), [](unsigned char c) { return c >= '0' && c <= '9'; })) {
    return make_error(Errc::parse_error, where + ": '" + printable(s, 20) + "' is not a count");
  }
  const std::uint64_t v = std::stoull(s);
  if (v > max) return make_error(Errc::parse_error, where + ": " + s + " exceeds " + std::to_string(max));
  return v;
}

Result<PcdHeader> parse_header(const std::filesystem::path& path, std::istream& in, std::uint64_t file_size) {
  const std::string name = path.string();
  std::map<std::string, std::vector<std::string>> keys;
  std::string line;
  std::size_t bytes = 0, number = 0;
  static const char* known[] = {"VERSION", "FIELDS", "SIZE", "TYPE", "COUNT", "WIDTH", "HEIGHT", "VIEWPOINT", "POINTS", "DATA"};
  while (keys.count("DATA") == 0) {
    if (!std::getline(in, line)) {
      if (number == 0) return make_error(Errc::parse_error, name + ": empty file, not a PCD file");
      return make_error(Errc::parse_error, name + ": the PCD header ends without a DATA line");
    }
    ++number;
    bytes += line.size() + 1;
    if (bytes > kMaxHeaderBytes) return make_error(Errc::parse_error, name + ": no complete PCD header in the first 64 KiB");
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.empty() || line[0] == '#') continue;
    std::istringstream words(line);
    std::string key, value;
    words >> key;
    const bool is_known = std::any_of(std::begin(known), std::end(known), [&](const char* k) { return key == k; });
    if (!is_known) {
      const std::string shown = printable(key, 24);
      return make_error(Errc::parse_error, name + ": not a PCD file (line " + std::to_string(number) + " starts with '" + shown + "', not a PCD header key)");
    }
    if (keys.count(key) != 0) return make_error(Errc::parse_error, name + ": PCD header key " + key + " appears twice");
    auto& values = keys[key];
    while (words >> value) values.push_back(value);
  }
  for (const char* key : {"FIELDS", "SIZE", "TYPE", "WIDTH", "DATA"}) {
    if (keys.count(key) == 0) return make_error(Errc::parse_error, name + ": PCD header has no " + key);
  }
  PcdHeader h;
  h.header_bytes = bytes;
  const auto& names = keys["FIELDS"];
  const auto& sizes = keys["SIZE"];
  const auto& types = keys["TYPE"];
  const std::vector<std::string> counts = keys.count("COUNT") ? keys["COUNT"] : std::vector<std::string>(names.size(), "1");
  if (names.empty() || sizes.size() != names.size() || types.size() != names.size() || counts.size() != names.size()) {
    return make_error(Errc::parse_error, name + ": PCD header FIELDS (" + std::to_string(names.size()) + "), SIZE (" + std::to_string(sizes.size()) +
                                             "), TYPE (" + std::to_string(types.size()) + ") and COUNT (" + std::to_string(counts.size()) +
                                             ") must list one value per field");
  }
  for (std::size_t i = 0; i < names.size(); ++i) {
    PcdField f;
    f.name = printable(names[i], 40);
    const std::string where = name + ": PCD field " + f.name;
    auto size = parse_count(sizes[i], where + " SIZE", 8);
    if (!size) return std::move(size).error();
    f.size = static_cast<std::size_t>(*size);
    if (f.size != 1 && f.size != 2 && f.size != 4 && f.size != 8) return make_error(Errc::parse_error, where + ": SIZE " + printable(sizes[i], 20) + " is not 1, 2, 4 or 8");
    if (types[i].size() != 1 || std::string("IUF").find(types[i][0]) == std::string::npos) {
      return make_error(Errc::parse_error, where + ": TYPE '" + printable(types[i], 8) + "' is not I, U or F");
    }
    f.type = types[i][0];
    if (f.type == 'F' && f.size != 4 && f.size != 8) return make_error(Errc::parse_error, where + ": a float of " + printable(sizes[i], 20) + " bytes");
    auto count = parse_count(counts[i], where + " COUNT", 1 << 16);
    if (!count) return std::move(count).error();
    if (*count == 0) return make_error(Errc::parse_error, where + ": COUNT 0");
    f.count = static_cast<std::size_t>(*count);
    f.offset = h.record;
    h.record += f.size * f.count;
    if (h.record > kMaxRecordBytes) return make_error(Errc::parse_error, name + ": PCD records of more than 1 MiB");
    h.fields.push_back(f);
  }
  auto single = [&](const char* key) -> Result<std::string> {
    if (keys[key].size() != 1) return make_error(Errc::parse_error, name + ": PCD header " + key + " needs one value");
    return keys[key][0];
  };
  auto width = single("WIDTH");
  if (!width) return std::move(width).error();
  auto w = parse_count(*width, name + ": PCD WIDTH", kMaxPoints);
  if (!w) return std::move(w).error();
  h.width = *w;
  if (keys.count("HEIGHT")) {
    auto height = single("HEIGHT");
    if (!height) return std::move(height).error();
    auto v = parse_count(*height, name + ": PCD HEIGHT", kMaxPoints);
    if (!v) return std::move(v).error();
    h.height = *v;
  }
  if (h.height != 0 && h.width > kMaxPoints / h.height) return make_error(Errc::parse_error, name + ": PCD WIDTH x HEIGHT is implausibly large");
  h.points = h.width * h.height;
  if (keys.count("POINTS")) {
    auto points = single("POINTS");
    if (!points) return std::move(points).error();
    auto v = parse_count(*points, name + ": PCD POINTS", kMaxPoints);
    if (!v) return std::move(v).error();
    if (*v != h.points) {
      return make_error(Errc::parse_error, name + ": PCD POINTS " + printable(*points, 20) + " is not WIDTH x HEIGHT (" + std::to_string(h.points) + ")");
    }
  }
  if (h.points == 0) return make_error(Errc::invalid_data, name + ": the PCD file holds no points (POINTS 0)");
  if (keys.count("VIEWPOINT")) {
    const auto& v = keys["VIEWPOINT"];
    if (v.size() != 7) return make_error(Errc::parse_error, name + ": PCD VIEWPOINT needs 7 numbers (tx ty tz qw qx qy qz)");
    for (std::size_t i = 0; i < 7; ++i) {
      char* end = nullptr;
      h.viewpoint[i] = std::strtod(v[i].c_str(), &end);
      if (end == v[i].c_str() || *end != '\0' || !std::isfinite(h.viewpoint[i])) {
        return make_error(Errc::parse_error, name + ": PCD VIEWPOINT value '" + printable(v[i], 20) + "' is not a finite number");
      }
    }
    const double qn = std::sqrt(h.viewpoint[3] * h.viewpoint[3] + h.viewpoint[4] * h.viewpoint[4] + h.viewpoint[5] * h.viewpoint[5] +
                                h.viewpoint[6] * h.viewpoint[6]);
    if (std::abs(qn - 1.0) > 1e-3) return make_error(Errc::invalid_data, name + ": PCD VIEWPOINT's quaternion has norm " + std::to_string(qn) + ", not 1: not a rigid pose");
  }
  auto data = single("DATA");
  if (!data) return std::move(data).error();
  h.data = *data;
  if (h.data != "ascii" && h.data != "binary" && h.data != "binary_compressed") {
    return make_error(Errc::parse_error, name + ": PCD DATA '" + printable(h.data, 20) + "' is not ascii, binary or binary_compressed");
  }
  if (h.data == "binary" && (file_size < h.header_bytes || (file_size - h.header_bytes) / h.record < h.points)) {
    return make_error(Errc::invalid_data, name + ": the PCD header promises " + std::to_string(h.points) + " points (" +
                                              std::to_string(h.points * h.record) + " bytes), the file holds " +
                                              std::to_string(file_size > h.header_bytes ? file_size - h.header_bytes : 0) + ": truncated");
  }
  return h;
}

// LZF (liblzf's format, as PCL writes it): decompresses exactly `out.size()` bytes.
bool lzf_decompress(const std::uint8_t* in, std::size_t in_size, std::vector<std::uint8_t>& out) {
  std::size_t ip = 0, op = 0;
  while (ip < in_size) {
    const std::size_t ctrl = in[ip++];
    if (ctrl < 32) {
      const std::size_t run = ctrl + 1;
      if (ip + run > in_size || op + run > out.size()) return false;
      std::memcpy(out.data() + op, in + ip, run);
      ip += run;
      op += run;
    } else {
      std::size_t length = ctrl >> 5;
      if (length == 7) {
        if (ip >= in_size) return false;
        length += in[ip++];
      }
      if (ip >= in_size) return false;
      const std::size_t back = ((ctrl & 0x1f) << 8) + in[ip++] + 1;
      length += 2;
      if (back > op || op + length > out.size()) return false;
      for (std::size_t k = 0; k < length; ++k, ++op) out[op] = out[op - back];  // may overlap
    }
  }
  return op == out.size();
}

double value_at(const std::uint8_t* p, const PcdField& f) {
  switch (f.type) {
    case 'F':
      if (f.size == 4) {
        float v;
        std::memcpy(&v, p, 4);
        return static_cast<double>(v);
      } else {
        double v;
        std::memcpy(&v, p, 8);
        return v;
      }
    case 'U': {
      std::uint64_t v = 0;
      std::memcpy(&v, p, f.size);
      return static_cast<double>(v);
    }
    default: {
      std::uint64_t v = 0;
      std::memcpy(&v, p, f.size);
      const int shift = static_cast<int>(64 - 8 * f.size);
      return static_cast<double>(static_cast<std::int64_t>(v << shift) >> shift);
    }
  }
}

int find(const PcdHeader& h, const char* name) {
  for (std::size_t i = 0; i < h.fields.size(); ++i) {
    if (h.fields[i].name == name) return static_cast<int>(i);
  }
  return -1;
}

// The largest value of an integer type, for scaling intensity to [0, 1].
double type_max(const PcdField& f) {
  if (f.type == 'F') return 0.0;
  const int bits = static_cast<int>(8 * f.size) - (f.type == 'I' ? 1 : 0);
  return std::ldexp(1.0, bits) - 1.0;
}

}  // namespace

Result<PcdScan> read_pcd_scan(const std::filesystem::path& path) {
  const std::string name = path.string();
  std::ifstream in;
  auto opened = open_input(path, in);
  if (!opened) return opened.error();
  const std::uint64_t file_size = *opened;
  auto header = parse_header(path, in, file_size);
  if (!header) return std::move(header).error();
  const PcdHeader& h = *header;
  const int ix = find(h, "x"), iy = find(h, "y"), iz = find(h, "z");
  if (ix < 0 || iy < 0 || iz < 0) return make_error(Errc::invalid_data, name + ": the PCD file has no x, y and z fields");
  for (int i : {ix, iy, iz}) {
    const PcdField& f = h.fields[static_cast<std::size_t>(i)];
    if (f.type != 'F' || f.count != 1) return make_error(Errc::invalid_data, name + ": PCD field " + f.name + " must be one float (TYPE F, COUNT 1)");
  }
  int ii = find(h, "intensity");
  const int irgb = find(h, "rgb") >= 0 ? find(h, "rgb") : find(h, "rgba");
  const int inx = find(h, "normal_x"), iny = find(h, "normal_y"), inz = find(h, "normal_z");
  if (irgb >= 0 && h.fields[static_cast<std::size_t>(irgb)].size != 4) return make_error(Errc::invalid_data, name + ": PCD field rgb must have 4 bytes");
  const bool normals = inx >= 0 && iny >= 0 && inz >= 0;
  const std::size_t n = static_cast<std::size_t>(h.points);

  // The data as rows of values: binary records are read as they are, compressed data is
  // decompressed and its per-field blocks read by stride, ascii lines parsed.
  std::vector<std::uint8_t> bytes;
  std::vector<double> ascii;  // n x (sum of counts)
  std::size_t ascii_stride = 0;
  std::vector<std::size_t> ascii_column(h.fields.size());
  // Binary records are read in chunks (no second copy of a storey's points).
  constexpr std::size_t kChunk = 1 << 16;
  std::size_t chunk_start = 0;
  if (h.data == "binary") {
    in.seekg(static_cast<std::streamoff>(h.header_bytes));
  } else if (h.data == "binary_compressed") {
    std::uint8_t sizes[8];
    in.read(reinterpret_cast<char*>(sizes), 8);
    if (!in) return make_error(Errc::invalid_data, name + ": binary_compressed PCD data ends before its sizes: truncated");
    std::uint32_t compressed, uncompressed;
    std::memcpy(&compressed, sizes, 4);
    std::memcpy(&uncompressed, sizes + 4, 4);
    if (static_cast<std::uint64_t>(uncompressed) != h.points * h.record) {
      return make_error(Errc::invalid_data, name + ": binary_compressed PCD data uncompresses to " + std::to_string(uncompressed) +
                                                " bytes, the header's points need " + std::to_string(h.points * h.record));
    }
    if (h.header_bytes + 8 + compressed > file_size) {
      return make_error(Errc::invalid_data, name + ": binary_compressed PCD data promises " + std::to_string(compressed) + " compressed bytes, the file holds " +
                                                std::to_string(file_size - h.header_bytes - 8) + ": truncated");
    }
    std::vector<std::uint8_t> packed(compressed);
    in.read(reinterpret_cast<char*>(packed.data()), static_cast<std::streamsize>(packed.size()));
    if (!in) return make_error(Errc::io_error, name + ": the PCD data cannot be read");
    bytes.resize(uncompressed);
    if (!lzf_decompress(packed.data(), packed.size(), bytes)) {
      return make_error(Errc::invalid_data, name + ": binary_compressed PCD data is corrupt (LZF stream does not decode to its size)");
    }
  } else {
    for (std::size_t i = 0; i < h.fields.size(); ++i) {
      ascii_column[i] = ascii_stride;
      ascii_stride += h.fields[i].count;
    }
    if (n > file_size / (2 * ascii_stride)) {
      return make_error(Errc::invalid_data, name + ": the PCD header promises " + std::to_string(n) + " points, more than a file of " +
                                                std::to_string(file_size) + " bytes can hold: truncated");
    }
    ascii.resize(n * ascii_stride);
    std::string line;
    std::size_t row = 0;
    while (row < n && std::getline(in, line)) {
      if (line.empty() || line == "\r") continue;
      const char* p = line.c_str();
      for (std::size_t c = 0; c < ascii_stride; ++c) {
        char* end = nullptr;
        const double v = std::strtod(p, &end);
        if (end == p) {
          return make_error(Errc::parse_error, name + ": PCD point " + std::to_string(row) + " has " + std::to_string(c) + " values, the header " +
                                                   std::to_string(ascii_stride));
        }
        ascii[row * ascii_stride + c] = v;
        p = end;
      }
      ++row;
    }
    if (row < n) return make_error(Errc::invalid_data, name + ": the PCD file holds " + std::to_string(row) + " of the " + std::to_string(n) + " points its header promises: truncated");
  }
  const bool compressed = h.data == "binary_compressed";
  auto get = [&](int field, std::size_t point) -> double {
    const PcdField& f = h.fields[static_cast<std::size_t>(field)];
    if (h.data == "ascii") return ascii[point * ascii_stride + ascii_column[static_cast<std::size_t>(field)]];
    // Compressed data holds each field's values for all points as one block.
    const std::size_t at = compressed ? n * f.offset + point * f.size * f.count : (point - chunk_start) * h.record + f.offset;
    return value_at(bytes.data() + at, f);
  };
  auto get_bits = [&](int field, std::size_t point) -> std::uint32_t {
    const PcdField& f = h.fields[static_cast<std::size_t>(field)];
    if (h.data == "ascii") {
      const double v = ascii[point * ascii_stride + ascii_column[static_cast<std::size_t>(field)]];
      if (f.type == 'F') {
        const float fv = static_cast<float>(v);
        std::uint32_t u;
        std::memcpy(&u, &fv, 4);
        return u;
      }
      return static_cast<std::uint32_t>(v);
    }
    const std::size_t at = compressed ? n * f.offset + point * 4 : (point - chunk_start) * h.record + f.offset;
    std::uint32_t u;
    std::memcpy(&u, bytes.data() + at, 4);
    return u;
  };

  PcdScan out;
  out.cloud.points.resize(n);
  out.cloud.intensity.resize(n);
  if (normals) out.cloud.normals.resize(n);
  double intensity_max = 0.0;
  for (std::size_t k = 0; k < n; ++k) {
    if (h.data == "binary" && k == chunk_start + (k == 0 ? 0 : kChunk)) {
      chunk_start = k;
      bytes.resize(std::min(kChunk, n - k) * h.record);
      in.read(reinterpret_cast<char*>(bytes.data()), static_cast<std::streamsize>(bytes.size()));
      if (!in) return make_error(Errc::io_error, name + ": the PCD data cannot be read at point " + std::to_string(k));
    }
    const Eigen::Vector3f p(static_cast<float>(get(ix, k)), static_cast<float>(get(iy, k)), static_cast<float>(get(iz, k)));
    out.cloud.points[k] = p;
    if (!p.allFinite()) ++out.non_finite;
    float value = 0.5f;
    if (ii >= 0) {
      const double v = get(ii, k);
      value = static_cast<float>(v);
      if (std::isfinite(v)) intensity_max = std::max(intensity_max, v);
    } else if (irgb >= 0) {
      const std::uint32_t c = get_bits(irgb, k);
      value = static_cast<float>(((c >> 16) & 0xFFu) + ((c >> 8) & 0xFFu) + (c & 0xFFu)) / (3.0f * 255.0f);
    }
    out.cloud.intensity[k] = value;
    if (normals) out.cloud.normals[k] = Eigen::Vector3f(static_cast<float>(get(inx, k)), static_cast<float>(get(iny, k)), static_cast<float>(get(inz, k)));
  }
  if (ii >= 0) {
    // Intensity to [0, 1]: integers by their type's range, floats beyond 1 by their maximum.
    out.intensity = true;
    const PcdField& f = h.fields[static_cast<std::size_t>(ii)];
    const double scale = f.type != 'F' ? type_max(f) : intensity_max > 1.0 ? intensity_max : 1.0;
    for (float& v : out.cloud.intensity) v = std::isfinite(v) ? static_cast<float>(std::clamp(static_cast<double>(v) / scale, 0.0, 1.0)) : 0.5f;
  }
  const auto& vp = h.viewpoint;
  if (vp != std::array<double, 7>{0, 0, 0, 1, 0, 0, 0}) {
    Pose T = Pose::Identity();
    T.linear() = Eigen::Quaterniond(vp[3], vp[4], vp[5], vp[6]).normalized().toRotationMatrix();
    T.translation() = Eigen::Vector3d(vp[0], vp[1], vp[2]);
    out.T_viewpoint = T;
  }
  return out;
}

Result<std::uint64_t> pcd_point_count(const std::filesystem::path& path) {
  std::ifstream in;
  auto opened = open_input(path, in);
  if (!opened) return opened.error();
  auto header = parse_header(path, in, *opened);
  if (!header) return std::move(header).error();
  return header->points;
}

Result<PointCloud> read_pcd(const std::filesystem::path& path) {
  auto scan = read_pcd_scan(path);
  if (!scan) return std::move(scan).error();
  return std::move(scan->cloud);
}

namespace {

// The header of a streamed file: its counts are written again, in place, when it is finished.
std::string stream_header(std::uint64_t points) {
  char counts[160];
  std::snprintf(counts, sizeof counts, "WIDTH %012llu\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS %012llu\nDATA binary\n",
                static_cast<unsigned long long>(points), static_cast<unsigned long long>(points));
  return std::string("# .PCD v0.7 - Point Cloud Data file format\nVERSION 0.7\nFIELDS x y z intensity\nSIZE 4 4 4 4\nTYPE F F F F\nCOUNT 1 1 1 1\n") + counts;
}

}  // namespace

Result<PcdStreamWriter> PcdStreamWriter::create(const std::filesystem::path& path) {
  const std::filesystem::path tmp = temporary_name(path);
  std::FILE* f = std::fopen(tmp.c_str(), "wb");
  if (f == nullptr) return make_error(Errc::io_error, path.string() + ": cannot create " + tmp.string());
  const std::string header = stream_header(0);
  if (std::fwrite(header.data(), 1, header.size(), f) != header.size()) {
    std::fclose(f);
    std::filesystem::remove(tmp);
    return make_error(Errc::io_error, path.string() + ": write failed (disk full?)");
  }
  return PcdStreamWriter(path, tmp, f);
}

PcdStreamWriter::PcdStreamWriter(PcdStreamWriter&& o) noexcept
    : path_(std::move(o.path_)), tmp_(std::move(o.tmp_)), file_(o.file_), points_(o.points_), failed_(o.failed_) {
  o.file_ = nullptr;
}

PcdStreamWriter::~PcdStreamWriter() {
  if (file_ != nullptr) {
    std::fclose(file_);
    std::error_code ec;
    std::filesystem::remove(tmp_, ec);
  }
}

Status PcdStreamWriter::append(const PointCloud& chunk) {
  if (file_ == nullptr) return make_error(Errc::invalid_argument, path_.string() + ": the writer is finished");
  if (!is_consistent(chunk)) return make_error(Errc::invalid_argument, path_.string() + ": point cloud arrays have inconsistent lengths");
  const bool written = write_xyzi_records(chunk, [&](const float* records, std::size_t m) { return std::fwrite(records, sizeof(float), 4 * m, file_) == 4 * m; });
  if (!written) {
    failed_ = true;
    return make_error(Errc::io_error, path_.string() + ": write failed (disk full?)");
  }
  points_ += chunk.size();
  return {};
}

Status PcdStreamWriter::finish() {
  if (file_ == nullptr) return make_error(Errc::invalid_argument, path_.string() + ": the writer is finished");
  if (failed_) return make_error(Errc::io_error, path_.string() + ": an earlier write failed");
  if (points_ == 0) return make_error(Errc::invalid_argument, path_.string() + ": refusing to write an empty point cloud");
  const std::string header = stream_header(points_);
  const bool ok = std::fseek(file_, 0, SEEK_SET) == 0 && std::fwrite(header.data(), 1, header.size(), file_) == header.size();
  const bool closed = std::fclose(file_) == 0;
  file_ = nullptr;
  if (!ok || !closed) {
    std::filesystem::remove(tmp_);
    return make_error(Errc::io_error, path_.string() + ": write failed (disk full?)");
  }
  return commit_file(tmp_, path_);
}

Status write_pcd(const std::filesystem::path& path, const PointCloud& cloud) {
  if (!is_consistent(cloud)) return make_error(Errc::invalid_argument, path.string() + ": point cloud arrays have inconsistent lengths");
  if (cloud.empty()) return make_error(Errc::invalid_argument, path.string() + ": refusing to write an empty point cloud");
  if (!cloud.has_normals()) {
    auto writer = PcdStreamWriter::create(path);
    if (!writer) return writer.error();
    if (Status s = writer->append(cloud); !s) return s;
    return writer->finish();
  }
  const std::filesystem::path tmp = temporary_name(path);
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) return make_error(Errc::io_error, path.string() + ": cannot create " + tmp.string());
    const std::size_t n = cloud.size();
    const bool normals = cloud.has_normals();
    out << "# .PCD v0.7 - Point Cloud Data file format\nVERSION 0.7\n"
        << (normals ? "FIELDS x y z intensity normal_x normal_y normal_z\nSIZE 4 4 4 4 4 4 4\nTYPE F F F F F F F\nCOUNT 1 1 1 1 1 1 1\n"
                    : "FIELDS x y z intensity\nSIZE 4 4 4 4\nTYPE F F F F\nCOUNT 1 1 1 1\n")
        << "WIDTH " << n << "\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS " << n << "\nDATA binary\n";
    // One pass in chunks, no copy of the cloud.
    constexpr std::size_t kChunk = 1 << 16;
    const std::size_t floats = normals ? 7 : 4;
    std::vector<float> records(std::min(kChunk, n) * floats);
    for (std::size_t done = 0; done < n;) {
      const std::size_t m = std::min(kChunk, n - done);
      for (std::size_t i = 0; i < m; ++i) {
        float* r = records.data() + i * floats;
        const Eigen::Vector3f& p = cloud.points[done + i];
        r[0] = p.x();
        r[1] = p.y();
        r[2] = p.z();
        r[3] = cloud.intensity[done + i];
        if (normals) {
          const Eigen::Vector3f& q = cloud.normals[done + i];
          r[4] = q.x();
          r[5] = q.y();
          r[6] = q.z();
        }
      }
      out.write(reinterpret_cast<const char*>(records.data()), static_cast<std::streamsize>(m * floats * sizeof(float)));
      done += m;
    }
    out.flush();
    if (!out) {
      out.close();
      std::filesystem::remove(tmp);
      return make_error(Errc::io_error, path.string() + ": write failed (disk full?)");
    }
  }
  return commit_file(tmp, path);
}

}  // namespace tlsbim
