// Writes E57 (ASTM E2807): one compressed-vector section per scan, then the XML section,
// then page 0 with the file header (e57_format.hpp for the page layer).
#include <algorithm>
#include <cmath>
#include <cstring>
#include <sstream>

#include "e57_format.hpp"
#include "tlsbim/common/e57_io.hpp"
#include "tlsbim/common/file_io.hpp"

namespace tlsbim {
namespace {

// A prototype field as written: floats of 4 or 8 bytes, or bit-packed integers.
struct OutField {
  std::string name;
  enum Kind { float_single, float_double, integer, scaled } kind = float_double;
  std::int64_t minimum = 0, maximum = 0;  // integer / scaled raw range
  double scale = 1.0;
  int bits = 0;
  std::uint64_t bits_per_value() const { return kind == float_single ? 32 : kind == float_double ? 64 : static_cast<std::uint64_t>(bits); }
};

// Appends values LSB first, the E57 bitPackCodec, through a 64-bit register.
class BitWriter {
 public:
  explicit BitWriter(std::vector<std::uint8_t>& out) : out_(out) {}
  ~BitWriter() { flush(); }
  void put(std::uint64_t value, int bits) {
    if (bits == 0) return;
    if (bits < 64) value &= (std::uint64_t{1} << bits) - 1;
    register_ |= value << fill_;
    const int room = 64 - fill_;
    if (bits >= room) {
      emit(register_, 8);
      register_ = room < 64 ? value >> room : 0;
      fill_ = bits - room;
    } else {
      fill_ += bits;
    }
  }
  void flush() {
    emit(register_, (fill_ + 7) / 8);
    register_ = 0;
    fill_ = 0;
  }

 private:
  void emit(std::uint64_t word, int bytes) {
    for (int i = 0; i < bytes; ++i) out_.push_back(static_cast<std::uint8_t>(word >> (8 * i)));
  }
  std::vector<std::uint8_t>& out_;
  std::uint64_t register_ = 0;
  int fill_ = 0;  // bits held in register_
};

std::string real(double v) {
  char b[40];
  std::snprintf(b, sizeof b, "%.17g", v);
  return b;
}

std::string cdata(const std::string& s) {
  std::string out = "<![CDATA[";
  std::size_t from = 0;
  for (std::size_t at; (at = s.find("]]>", from)) != std::string::npos; from = at + 3) out += s.substr(from, at - from) + "]]]]><![CDATA[>";
  return out + s.substr(from) + "]]>";
}

// A GUID-shaped name derived from the content, so that the same scans give the same file.
std::string guid_of(const std::string& seed) {
  std::uint64_t h1 = 1469598103934665603ull, h2 = 0x9E3779B97F4A7C15ull;
  for (const char ch : seed) {
    const auto c = static_cast<unsigned char>(ch);
    h1 = (h1 ^ c) * 1099511628211ull;
    h2 = (h2 ^ c) * 0x100000001B3ull + 0x7F4A7C15ull;
  }
  char b[48];
  std::snprintf(b, sizeof b, "{%08X-%04X-%04X-%04X-%012llX}", static_cast<unsigned>(h1 >> 32), static_cast<unsigned>((h1 >> 16) & 0xFFFFu),
                static_cast<unsigned>(h1 & 0xFFFFu), static_cast<unsigned>(h2 >> 48), static_cast<unsigned long long>(h2 & 0xFFFFFFFFFFFFull));
  return b;
}

std::string float_element(const char* name, double v) { return std::string("<") + name + " type=\"Float\">" + real(v) + "</" + name + ">"; }

// Where a field's values come from.
enum class Source { x = 0, y = 1, z = 2, range, azimuth, elevation, intensity, grey, invalid };

Source source_of(const std::string& field) {
  if (field == "cartesianX") return Source::x;
  if (field == "cartesianY") return Source::y;
  if (field == "cartesianZ") return Source::z;
  if (field == "sphericalRange") return Source::range;
  if (field == "sphericalAzimuth") return Source::azimuth;
  if (field == "sphericalElevation") return Source::elevation;
  if (field == "intensity") return Source::intensity;
  if (field.rfind("color", 0) == 0) return Source::grey;
  return Source::invalid;
}

struct ScanPlan {
  std::vector<OutField> fields;
  std::size_t records_per_packet = 0;
  std::uint64_t section_start = 0;  // logical
  Eigen::Vector3d lo = Eigen::Vector3d::Zero(), hi = Eigen::Vector3d::Zero();
};

ScanPlan plan_scan(const E57WriteScan& scan, const E57WriteOptions& options) {
  ScanPlan plan;
  const PointCloud& cloud = *scan.cloud_scan;
  if (!cloud.empty()) {
    plan.lo = plan.hi = cloud.points[0].cast<double>();
    for (const auto& p : cloud.points) {
      plan.lo = plan.lo.cwiseMin(p.cast<double>());
      plan.hi = plan.hi.cwiseMax(p.cast<double>());
    }
  }
  const bool spherical = options.coordinates == E57Coordinates::spherical;
  if (spherical) {
    for (const char* n : {"sphericalRange", "sphericalAzimuth", "sphericalElevation"}) plan.fields.push_back({n, OutField::float_double});
  } else if (options.coordinates == E57Coordinates::cartesian_scaled) {
    const char* names[3] = {"cartesianX", "cartesianY", "cartesianZ"};
    for (int a = 0; a < 3; ++a) {
      OutField f{names[a], OutField::scaled};
      f.scale = options.resolution_m;
      f.minimum = static_cast<std::int64_t>(std::floor(plan.lo[a] / f.scale)) - 1;
      f.maximum = static_cast<std::int64_t>(std::ceil(plan.hi[a] / f.scale)) + 1;
      f.bits = e57::bits_for_range(f.minimum, f.maximum);
      plan.fields.push_back(f);
    }
  } else {
    for (const char* n : {"cartesianX", "cartesianY", "cartesianZ"}) plan.fields.push_back({n, OutField::float_double});
  }
  plan.fields.push_back({"intensity", OutField::float_single});
  if (options.colour) {
    for (const char* n : {"colorRed", "colorGreen", "colorBlue"}) plan.fields.push_back({n, OutField::integer, 0, 255, 1.0, 8});
  }
  if (options.invalid_flags) plan.fields.push_back({spherical ? "sphericalInvalidState" : "cartesianInvalidState", OutField::integer, 0, 2, 1.0, 2});
  std::uint64_t bits = 0;
  for (const auto& f : plan.fields) bits += f.bits_per_value();
  // Whole bytes in every stream of a full packet: records in multiples of 8.
  const std::uint64_t room = 8 * (e57::kMaxPacketSize - e57::kDataPacketHeaderSize - 2 * plan.fields.size() - 8);
  plan.records_per_packet = static_cast<std::size_t>(std::max<std::uint64_t>(8, room / std::max<std::uint64_t>(bits, 1) / 8 * 8));
  return plan;
}

std::uint64_t stream_bytes(const OutField& f, std::size_t records) { return (f.bits_per_value() * records + 7) / 8; }

std::uint64_t packet_bytes(const ScanPlan& plan, std::size_t records) {
  std::uint64_t n = e57::kDataPacketHeaderSize + 2 * plan.fields.size();
  for (const auto& f : plan.fields) n += stream_bytes(f, records);
  return (n + 3) / 4 * 4;
}

std::uint64_t section_bytes(const ScanPlan& plan, std::size_t records) {
  std::uint64_t n = e57::kSectionHeaderSize;
  for (std::size_t done = 0; done < records; done += plan.records_per_packet) n += packet_bytes(plan, std::min(plan.records_per_packet, records - done));
  return n;
}

Status write_section(e57::PagedWriter& w, const E57WriteScan& scan, const ScanPlan& plan, const E57WriteOptions&) {
  const PointCloud& cloud = *scan.cloud_scan;
  const std::size_t n = cloud.size();
  std::uint8_t header[e57::kSectionHeaderSize] = {};
  header[0] = e57::kCompressedVectorSection;
  e57::put_le(header + 8, section_bytes(plan, n), 8);
  e57::put_le(header + 16, e57::physical_of(plan.section_start + e57::kSectionHeaderSize), 8);
  e57::put_le(header + 24, 0, 8);  // no index packets
  if (Status s = w.write(header, sizeof header); !s) return s;
  std::vector<std::vector<std::uint8_t>> streams(plan.fields.size());
  std::vector<std::uint8_t> packet;
  std::vector<double> values;
  std::vector<Source> sources;
  for (const OutField& F : plan.fields) sources.push_back(source_of(F.name));
  for (std::size_t done = 0; done < n;) {
    const std::size_t m = std::min(plan.records_per_packet, n - done);
    for (auto& s : streams) s.clear();
    for (std::size_t f = 0; f < plan.fields.size(); ++f) {
      const OutField& F = plan.fields[f];
      std::vector<std::uint8_t>& out = streams[f];
      // The field's values for this packet, then encoded in one tight loop.
      values.resize(m);
      const Source source = sources[f];
      for (std::size_t i = 0; i < m; ++i) {
        const std::size_t k = done + i;
        switch (source) {
          case Source::x:
          case Source::y:
          case Source::z:
            values[i] = static_cast<double>(cloud.points[k][static_cast<Eigen::Index>(source)]);
            break;
          case Source::range:
            values[i] = static_cast<double>(cloud.points[k].norm());
            break;
          case Source::azimuth:
            values[i] = std::atan2(static_cast<double>(cloud.points[k].y()), static_cast<double>(cloud.points[k].x()));
            break;
          case Source::elevation: {
            const Eigen::Vector3d p = cloud.points[k].cast<double>();
            const double r = p.norm();
            values[i] = r > 0.0 ? std::asin(std::clamp(p.z() / r, -1.0, 1.0)) : 0.0;
            break;
          }
          case Source::intensity:
            values[i] = static_cast<double>(cloud.intensity[k]);
            break;
          case Source::grey:
            values[i] = std::round(std::clamp(static_cast<double>(cloud.intensity[k]), 0.0, 1.0) * 255.0);
            break;
          case Source::invalid:
            values[i] = scan.invalid != nullptr && (*scan.invalid)[k] != 0 ? 2.0 : 0.0;
            break;
        }
      }
      switch (F.kind) {
        case OutField::float_single: {
          out.resize(4 * m);
          for (std::size_t i = 0; i < m; ++i) {
            const float x = static_cast<float>(values[i]);
            std::memcpy(out.data() + 4 * i, &x, 4);
          }
          break;
        }
        case OutField::float_double:
          out.resize(8 * m);
          std::memcpy(out.data(), values.data(), 8 * m);
          break;
        case OutField::integer:
        case OutField::scaled: {
          out.reserve(static_cast<std::size_t>(stream_bytes(F, m)));
          BitWriter bits(out);
          for (std::size_t i = 0; i < m; ++i) {
            const double v = values[i];
            const std::int64_t raw = F.kind == OutField::scaled ? static_cast<std::int64_t>(std::llround(v / F.scale)) : static_cast<std::int64_t>(v);
            bits.put(static_cast<std::uint64_t>(std::clamp(raw, F.minimum, F.maximum) - F.minimum), F.bits);
          }
          break;
        }
      }
    }
    const std::uint64_t length = packet_bytes(plan, m);
    packet.assign(static_cast<std::size_t>(length), 0);
    packet[0] = e57::kDataPacket;
    e57::put_le(packet.data() + 2, length - 1, 2);
    e57::put_le(packet.data() + 4, plan.fields.size(), 2);
    std::size_t at = e57::kDataPacketHeaderSize + 2 * plan.fields.size();
    for (std::size_t f = 0; f < streams.size(); ++f) {
      e57::put_le(packet.data() + e57::kDataPacketHeaderSize + 2 * f, streams[f].size(), 2);
      if (!streams[f].empty()) std::memcpy(packet.data() + at, streams[f].data(), streams[f].size());
      at += streams[f].size();
    }
    if (Status s = w.write(packet.data(), packet.size()); !s) return s;
    done += m;
  }
  return {};
}

std::string scan_xml(const E57WriteScan& scan, const ScanPlan& plan, const E57WriteOptions& options, std::size_t k) {
  std::ostringstream x;
  const Eigen::Quaterniond q(scan.T_world_scan.rotation());
  const Eigen::Vector3d t = scan.T_world_scan.translation();
  x << "<vectorChild type=\"Structure\">"
    << "<guid type=\"String\">" << cdata(guid_of("scan " + std::to_string(k) + " " + scan.name + " " + std::to_string(scan.cloud_scan->size()))) << "</guid>"
    << "<name type=\"String\">" << cdata(scan.name) << "</name>"
    << "<pose type=\"Structure\"><rotation type=\"Structure\">" << float_element("w", q.w()) << float_element("x", q.x()) << float_element("y", q.y())
    << float_element("z", q.z()) << "</rotation><translation type=\"Structure\">" << float_element("x", t.x()) << float_element("y", t.y())
    << float_element("z", t.z()) << "</translation></pose>"
    << "<cartesianBounds type=\"Structure\">" << float_element("xMinimum", plan.lo.x()) << float_element("xMaximum", plan.hi.x())
    << float_element("yMinimum", plan.lo.y()) << float_element("yMaximum", plan.hi.y()) << float_element("zMinimum", plan.lo.z())
    << float_element("zMaximum", plan.hi.z()) << "</cartesianBounds>"
    << "<intensityLimits type=\"Structure\">" << float_element("intensityMinimum", 0.0) << float_element("intensityMaximum", 1.0) << "</intensityLimits>";
  if (options.colour) {
    x << "<colorLimits type=\"Structure\">";
    for (const char* c : {"Red", "Green", "Blue"}) {
      x << "<color" << c << "Minimum type=\"Integer\">0</color" << c << "Minimum><color" << c << "Maximum type=\"Integer\">255</color" << c << "Maximum>";
    }
    x << "</colorLimits>";
  }
  x << "<points type=\"CompressedVector\" fileOffset=\"" << e57::physical_of(plan.section_start) << "\" recordCount=\"" << scan.cloud_scan->size()
    << "\"><prototype type=\"Structure\">";
  for (const auto& f : plan.fields) {
    switch (f.kind) {
      case OutField::float_double:
        x << "<" << f.name << " type=\"Float\" precision=\"double\"/>";
        break;
      case OutField::float_single:
        x << "<" << f.name << " type=\"Float\" precision=\"single\" minimum=\"0\" maximum=\"1\"/>";
        break;
      case OutField::integer:
        x << "<" << f.name << " type=\"Integer\" minimum=\"" << f.minimum << "\" maximum=\"" << f.maximum << "\"/>";
        break;
      case OutField::scaled:
        x << "<" << f.name << " type=\"ScaledInteger\" minimum=\"" << f.minimum << "\" maximum=\"" << f.maximum << "\" scale=\"" << real(f.scale)
          << "\" offset=\"0\"/>";
        break;
    }
  }
  x << "</prototype><codecs type=\"Vector\" allowHeterogeneousChildren=\"1\"></codecs></points></vectorChild>";
  return x.str();
}

Status write_all(std::FILE* file, const std::string& name, const std::vector<E57WriteScan>& scans, const E57WriteOptions& options) {
  e57::PagedWriter w(file, name);
  const std::uint8_t zeros[e57::kFileHeaderSize] = {};
  if (Status s = w.write(zeros, sizeof zeros); !s) return s;  // the header's place, filled in by finish()
  std::string data3d;
  for (std::size_t k = 0; k < scans.size(); ++k) {
    if (Status s = w.pad_to(8); !s) return s;
    ScanPlan plan = plan_scan(scans[k], options);
    plan.section_start = w.logical_position();
    if (Status s = write_section(w, scans[k], plan, options); !s) return s;
    data3d += scan_xml(scans[k], plan, options, k);
  }
  if (Status s = w.pad_to(8); !s) return s;
  std::string seed;
  for (const auto& s : scans) seed += s.name + ":" + std::to_string(s.cloud_scan->size()) + ";";
  const std::string xml = std::string("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n") +
                          "<e57Root type=\"Structure\" xmlns=\"http://www.astm.org/COMMIT/E57/2010-e57-v1.0\">"
                          "<formatName type=\"String\"><![CDATA[ASTM E57 3D Imaging Data File]]></formatName>"
                          "<guid type=\"String\">" + cdata(guid_of(seed)) + "</guid>"
                          "<versionMajor type=\"Integer\">1</versionMajor><versionMinor type=\"Integer\">0</versionMinor>"
                          "<e57LibraryVersion type=\"String\"><![CDATA[tlsbim]]></e57LibraryVersion>"
                          "<coordinateMetadata type=\"String\"><![CDATA[]]></coordinateMetadata>"
                          "<data3D type=\"Vector\" allowHeterogeneousChildren=\"1\">" + data3d + "</data3D>"
                          "<images2D type=\"Vector\" allowHeterogeneousChildren=\"1\"></images2D></e57Root>\n";
  const std::uint64_t xml_logical = w.logical_position();
  if (Status s = w.write(reinterpret_cast<const std::uint8_t*>(xml.data()), xml.size()); !s) return s;
  const std::uint64_t pages = (w.logical_position() + e57::kPageData - 1) / e57::kPageData;
  std::array<std::uint8_t, e57::kFileHeaderSize> header{};
  std::memcpy(header.data(), e57::kSignature, 8);
  e57::put_le(header.data() + 8, 1, 4);   // major version
  e57::put_le(header.data() + 12, 0, 4);  // minor version
  e57::put_le(header.data() + 16, pages * e57::kPageSize, 8);
  e57::put_le(header.data() + 24, e57::physical_of(xml_logical), 8);
  e57::put_le(header.data() + 32, xml.size(), 8);
  e57::put_le(header.data() + 40, e57::kPageSize, 8);
  std::uint64_t physical = 0;
  if (Status s = w.finish(header, physical); !s) return s;
  if (physical != pages * e57::kPageSize) return make_error(Errc::io_error, name + ": internal error: the file has " + std::to_string(physical) + " bytes, not " + std::to_string(pages * e57::kPageSize));
  return {};
}

}  // namespace

Status write_e57(const std::filesystem::path& path, const std::vector<E57WriteScan>& scans, const E57WriteOptions& options) {
  const std::string name = path.string();
  if (scans.empty()) return make_error(Errc::invalid_argument, name + ": no scans to write");
  if (!(options.resolution_m > 0.0) || !std::isfinite(options.resolution_m)) return make_error(Errc::invalid_argument, name + ": the E57 resolution must be positive");
  for (std::size_t k = 0; k < scans.size(); ++k) {
    const E57WriteScan& s = scans[k];
    const std::string where = name + ": scan " + std::to_string(k) + " ('" + s.name + "')";
    if (s.cloud_scan == nullptr || !is_consistent(*s.cloud_scan)) return make_error(Errc::invalid_argument, where + ": no point cloud, or inconsistent arrays");
    if (s.invalid != nullptr && s.invalid->size() != s.cloud_scan->size()) return make_error(Errc::invalid_argument, where + ": invalid flags do not match the points");
    if (!s.T_world_scan.matrix().allFinite()) return make_error(Errc::invalid_argument, where + ": its pose is not finite");
    for (const auto& p : s.cloud_scan->points) {
      if (!p.allFinite()) return make_error(Errc::invalid_argument, where + ": a point is not finite");
    }
    if (options.coordinates == E57Coordinates::cartesian_scaled) {
      for (const auto& p : s.cloud_scan->points) {
        if (p.cwiseAbs().maxCoeff() / options.resolution_m > 4e18) return make_error(Errc::invalid_argument, where + ": coordinates too large for the resolution");
      }
    }
  }
  const std::filesystem::path tmp = temporary_name(path);
  std::FILE* f = std::fopen(tmp.c_str(), "wb");
  if (f == nullptr) return make_error(Errc::io_error, name + ": cannot create " + tmp.string());
  std::vector<char> buffer(1 << 20);
  std::setvbuf(f, buffer.data(), _IOFBF, buffer.size());
  Status written = write_all(f, name, scans, options);
  if (std::fclose(f) != 0 && written) written = make_error(Errc::io_error, name + ": write failed (disk full?)");
  if (!written) {
    std::filesystem::remove(tmp);
    return written;
  }
  return commit_file(tmp, path);
}

}  // namespace tlsbim
