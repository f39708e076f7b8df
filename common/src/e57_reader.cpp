// Reads E57 (ASTM E2807): the header and XML section with libxml2, the compressed vectors
// packet by packet (e57_format.hpp for the page layer).
#include <libxml/parser.h>
#include <libxml/tree.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>

#include "e57_format.hpp"
#include "tlsbim/common/e57_io.hpp"

namespace tlsbim {

namespace {

using e57::le_u16;
using e57::le_u64;

enum class FieldKind { floating, integer, scaled };

struct FieldSpec {
  std::string name;
  FieldKind kind = FieldKind::floating;
  bool single = false;                            // float precision
  std::int64_t minimum = 0, maximum = 0;          // integer and scaled: the raw range
  int bits = 0;                                   // bit-packed width
  double scale = 1.0, offset = 0.0;               // scaled: value = raw * scale + offset
  std::optional<double> float_minimum, float_maximum;  // a float field's declared range
  std::size_t value_bytes() const { return single ? 4 : 8; }
  std::optional<double> low() const { return kind == FieldKind::floating ? float_minimum : std::optional<double>(value(minimum)); }
  std::optional<double> high() const { return kind == FieldKind::floating ? float_maximum : std::optional<double>(value(maximum)); }
  double value(std::int64_t raw) const { return kind == FieldKind::scaled ? static_cast<double>(raw) * scale + offset : static_cast<double>(raw); }
};

struct ScanLayout {
  std::uint64_t file_offset = 0;
  std::uint64_t records = 0;
  std::vector<FieldSpec> fields;
  std::optional<double> intensity_minimum, intensity_maximum;
  std::optional<double> colour_maximum;
};

// ---- XML helpers: elements by local name, typed E57 values ----

const xmlNode* child(const xmlNode* node, const char* name) {
  for (const xmlNode* c = node != nullptr ? node->children : nullptr; c != nullptr; c = c->next) {
    if (c->type == XML_ELEMENT_NODE && std::strcmp(reinterpret_cast<const char*>(c->name), name) == 0) return c;
  }
  return nullptr;
}

std::vector<const xmlNode*> element_children(const xmlNode* node) {
  std::vector<const xmlNode*> out;
  for (const xmlNode* c = node != nullptr ? node->children : nullptr; c != nullptr; c = c->next) {
    if (c->type == XML_ELEMENT_NODE) out.push_back(c);
  }
  return out;
}

std::optional<std::string> attribute(const xmlNode* node, const char* name) {
  xmlChar* v = xmlGetProp(node, reinterpret_cast<const xmlChar*>(name));
  if (v == nullptr) return std::nullopt;
  std::string s(reinterpret_cast<const char*>(v));
  xmlFree(v);
  return s;
}

std::string text(const xmlNode* node) {
  xmlChar* v = xmlNodeGetContent(node);
  if (v == nullptr) return {};
  std::string s(reinterpret_cast<const char*>(v));
  xmlFree(v);
  const auto b = s.find_first_not_of(" \t\r\n"), e = s.find_last_not_of(" \t\r\n");
  return b == std::string::npos ? std::string() : s.substr(b, e - b + 1);
}

std::string type_of(const xmlNode* node) { return attribute(node, "type").value_or(""); }

class XmlError {
 public:
  explicit XmlError(std::string file) : file_(std::move(file)) {}
  Error at(const std::string& where, const std::string& what) const {
    return make_error(Errc::invalid_data, file_ + ": XML section, " + where + ": " + what);
  }

 private:
  std::string file_;
};

Result<std::int64_t> parse_int(const std::string& s, const XmlError& err, const std::string& where) {
  if (s.empty()) return std::int64_t{0};  // E57: an Integer without content is 0
  errno = 0;
  char* end = nullptr;
  const long long v = std::strtoll(s.c_str(), &end, 10);
  if (errno != 0 || end == s.c_str() || *end != '\0') return err.at(where, "'" + printable(s, 40) + "' is not an integer");
  return static_cast<std::int64_t>(v);
}

Result<double> parse_double(const std::string& s, const XmlError& err, const std::string& where) {
  if (s.empty()) return 0.0;
  char* end = nullptr;
  const double v = std::strtod(s.c_str(), &end);
  if (end == s.c_str() || *end != '\0') return err.at(where, "'" + printable(s, 40) + "' is not a number");
  return v;
}

// A numeric element (Float, Integer or ScaledInteger) as a double.
Result<double> number(const xmlNode* node, const XmlError& err, const std::string& where) {
  const std::string type = type_of(node);
  if (type == "Float") return parse_double(text(node), err, where);
  if (type == "Integer") {
    auto v = parse_int(text(node), err, where);
    if (!v) return std::move(v).error();
    return static_cast<double>(*v);
  }
  if (type == "ScaledInteger") {
    auto raw = parse_int(text(node), err, where);
    if (!raw) return std::move(raw).error();
    double scale = 1.0, offset = 0.0;
    if (auto s = attribute(node, "scale")) {
      auto v = parse_double(*s, err, where + "@scale");
      if (!v) return std::move(v).error();
      scale = *v;
    }
    if (auto o = attribute(node, "offset")) {
      auto v = parse_double(*o, err, where + "@offset");
      if (!v) return std::move(v).error();
      offset = *v;
    }
    return static_cast<double>(*raw) * scale + offset;
  }
  return err.at(where, "expected a Float, Integer or ScaledInteger, found type '" + printable(type) + "'");
}

Result<std::optional<double>> optional_number(const xmlNode* parent, const char* name, const XmlError& err, const std::string& where) {
  const xmlNode* n = child(parent, name);
  if (n == nullptr) return std::optional<double>{};
  auto v = number(n, err, where + "/" + name);
  if (!v) return std::move(v).error();
  return std::optional<double>(*v);
}

Result<FieldSpec> field_spec(const xmlNode* node, const XmlError& err, const std::string& where) {
  FieldSpec f;
  f.name = printable(reinterpret_cast<const char*>(node->name));
  const std::string type = type_of(node);
  auto int_attr = [&](const char* name, std::int64_t fallback) -> Result<std::int64_t> {
    auto a = attribute(node, name);
    return a ? parse_int(*a, err, where + "@" + name) : Result<std::int64_t>(fallback);
  };
  auto real_attr = [&](const char* name) -> Result<std::optional<double>> {
    auto a = attribute(node, name);
    if (!a) return std::optional<double>{};
    auto v = parse_double(*a, err, where + "@" + name);
    if (!v) return std::move(v).error();
    return std::optional<double>(*v);
  };
  if (type == "Float") {
    f.kind = FieldKind::floating;
    const std::string precision = attribute(node, "precision").value_or("double");
    if (precision != "single" && precision != "double") return err.at(where, "precision '" + printable(precision) + "' is neither single nor double");
    f.single = precision == "single";
    auto lo = real_attr("minimum"), hi = real_attr("maximum");
    if (!lo) return std::move(lo).error();
    if (!hi) return std::move(hi).error();
    f.float_minimum = *lo;
    f.float_maximum = *hi;
    return f;
  }
  if (type != "Integer" && type != "ScaledInteger") {
    return err.at(where, "field type '" + printable(type) + "' is not supported in a point record (Float, Integer, ScaledInteger are)");
  }
  f.kind = type == "Integer" ? FieldKind::integer : FieldKind::scaled;
  auto lo = int_attr("minimum", std::numeric_limits<std::int64_t>::min());
  auto hi = int_attr("maximum", std::numeric_limits<std::int64_t>::max());
  if (!lo) return std::move(lo).error();
  if (!hi) return std::move(hi).error();
  if (*hi < *lo) return err.at(where, "maximum " + std::to_string(*hi) + " is below minimum " + std::to_string(*lo));
  f.minimum = *lo;
  f.maximum = *hi;
  f.bits = e57::bits_for_range(f.minimum, f.maximum);
  if (f.kind == FieldKind::scaled) {
    auto s = real_attr("scale"), o = real_attr("offset");
    if (!s) return std::move(s).error();
    if (!o) return std::move(o).error();
    f.scale = s->value_or(1.0);
    f.offset = o->value_or(0.0);
    if (!(f.scale != 0.0) || !std::isfinite(f.scale) || !std::isfinite(f.offset)) return err.at(where, "scale and offset must be finite, scale non-zero");
  }
  return f;
}

Result<std::optional<Pose>> pose_of(const xmlNode* scan, const XmlError& err, const std::string& where) {
  const xmlNode* pose = child(scan, "pose");
  if (pose == nullptr) return std::optional<Pose>{};
  Pose T = Pose::Identity();
  if (const xmlNode* r = child(pose, "rotation")) {
    double q[4] = {1.0, 0.0, 0.0, 0.0};
    const char* names[4] = {"w", "x", "y", "z"};
    for (int i = 0; i < 4; ++i) {
      auto v = optional_number(r, names[i], err, where + "/pose/rotation");
      if (!v) return std::move(v).error();
      q[i] = v->value_or(i == 0 ? 1.0 : 0.0);
    }
    const double norm = std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
    if (!std::isfinite(norm) || std::abs(norm - 1.0) > 1e-3) {
      return err.at(where + "/pose/rotation", "the quaternion has norm " + std::to_string(norm) + ", not 1: the pose is not a rigid transform");
    }
    T.linear() = Eigen::Quaterniond(q[0] / norm, q[1] / norm, q[2] / norm, q[3] / norm).toRotationMatrix();
  }
  if (const xmlNode* t = child(pose, "translation")) {
    const char* names[3] = {"x", "y", "z"};
    for (int i = 0; i < 3; ++i) {
      auto v = optional_number(t, names[i], err, where + "/pose/translation");
      if (!v) return std::move(v).error();
      if (v->has_value() && !std::isfinite(**v)) return err.at(where + "/pose/translation", "not finite");
      T.translation()[i] = v->value_or(0.0);
    }
  }
  return std::optional<Pose>(T);
}

// ---- the compressed vector's byte streams ----

__extension__ typedef unsigned __int128 u128;

// One field's bytes across packets; values are taken from the front, partial bits kept.
struct FieldStream {
  std::vector<std::uint8_t> bytes;
  std::uint64_t bit = 0;  // consumed bits

  std::uint64_t available(const FieldSpec& f) const {
    const std::uint64_t total = 8 * static_cast<std::uint64_t>(bytes.size()) - bit;
    if (f.kind == FieldKind::floating) return total / (8 * f.value_bytes());
    return f.bits == 0 ? std::numeric_limits<std::uint64_t>::max() : total / static_cast<std::uint64_t>(f.bits);
  }
  // Decodes the next n values (available() of them at least) into out.
  void take(const FieldSpec& f, std::size_t n, double* out) {
    if (n == 0) return;
    if (f.kind == FieldKind::floating) {
      const std::uint8_t* at = bytes.data() + bit / 8;
      if (f.single) {
        for (std::size_t i = 0; i < n; ++i) {
          float v;
          std::memcpy(&v, at + 4 * i, 4);
          out[i] = static_cast<double>(v);
        }
      } else {
        std::memcpy(out, at, 8 * n);
      }
      bit += 8 * f.value_bytes() * n;
      return;
    }
    if (f.bits == 0) {
      std::fill(out, out + n, f.value(f.minimum));
      return;
    }
    const std::uint64_t mask = f.bits < 64 ? (std::uint64_t{1} << f.bits) - 1 : ~std::uint64_t{0};
    const auto base = static_cast<std::uint64_t>(f.minimum);
    const bool scaled = f.kind == FieldKind::scaled;
    for (std::size_t i = 0; i < n; ++i) {
      const std::size_t byte = static_cast<std::size_t>(bit >> 3);
      const int shift = static_cast<int>(bit & 7u);
      std::uint64_t raw;
      if (shift + f.bits <= 64 && byte + 8 <= bytes.size()) {
        std::uint64_t word;
        std::memcpy(&word, bytes.data() + byte, 8);
        raw = word >> shift;
      } else {
        u128 acc = 0;
        const int need = (shift + f.bits + 7) / 8;
        for (int k = 0; k < need; ++k) acc |= static_cast<u128>(bytes[byte + static_cast<std::size_t>(k)]) << (8 * k);
        raw = static_cast<std::uint64_t>(acc >> shift);
      }
      bit += static_cast<std::uint64_t>(f.bits);
      const auto v = static_cast<std::int64_t>(base + (raw & mask));
      out[i] = scaled ? static_cast<double>(v) * f.scale + f.offset : static_cast<double>(v);
    }
  }
  void compact() {
    const std::size_t whole = static_cast<std::size_t>(bit / 8);
    bytes.erase(bytes.begin(), bytes.begin() + static_cast<std::ptrdiff_t>(whole));
    bit -= 8 * static_cast<std::uint64_t>(whole);
  }
};

}  // namespace

struct E57Reader::Layout {
  std::vector<ScanLayout> scans;
};

E57Reader::E57Reader() = default;
E57Reader::E57Reader(E57Reader&&) noexcept = default;
E57Reader& E57Reader::operator=(E57Reader&&) noexcept = default;
E57Reader::~E57Reader() = default;

Result<E57Reader> E57Reader::open(const std::filesystem::path& path) {
  const std::string name = path.string();
  auto paged = e57::PagedReader::open(path);
  if (!paged) return std::move(paged).error();
  if (paged->physical_length() < e57::kPageSize) {
    return make_error(Errc::invalid_data, name + ": " + std::to_string(paged->physical_length()) + " bytes is shorter than one E57 page: not an E57 file or truncated");
  }
  std::uint8_t h[e57::kFileHeaderSize];
  {
    // The signature first, so that a file of another kind is named as such, not as a bad CRC.
    std::FILE* f = std::fopen(path.c_str(), "rb");
    char sig[8] = {};
    const bool read = f != nullptr && std::fread(sig, 1, 8, f) == 8;
    if (f != nullptr) std::fclose(f);
    if (!read || std::memcmp(sig, e57::kSignature, 8) != 0) return make_error(Errc::parse_error, name + ": not an E57 file (no ASTM-E57 signature)");
  }
  if (Status s = paged->read(0, h, sizeof h); !s) return s.error();
  const std::uint32_t major = e57::le_u32(h + 8);
  const std::uint64_t physical_length = le_u64(h + 16), xml_offset = le_u64(h + 24), xml_length = le_u64(h + 32), page_size = le_u64(h + 40);
  if (major != 1) return make_error(Errc::invalid_data, name + ": E57 version " + std::to_string(major) + " is not supported (1 is)");
  if (page_size != e57::kPageSize) return make_error(Errc::invalid_data, name + ": page size " + std::to_string(page_size) + " (the standard's is 1024)");
  if (physical_length > paged->physical_length()) {
    return make_error(Errc::invalid_data, name + ": the header promises " + std::to_string(physical_length) + " bytes, the file has " +
                                              std::to_string(paged->physical_length()) + ": truncated");
  }
  if (physical_length % e57::kPageSize != 0) return make_error(Errc::invalid_data, name + ": file length " + std::to_string(physical_length) + " is not whole pages");
  if (!e57::is_data_byte(xml_offset) || e57::logical_of(xml_offset) + xml_length > paged->logical_length() || xml_length == 0) {
    return make_error(Errc::invalid_data, name + ": the XML section (offset " + std::to_string(xml_offset) + ", " + std::to_string(xml_length) +
                                              " bytes) does not lie inside the file");
  }
  if (xml_length > (std::uint64_t{256} << 20)) return make_error(Errc::invalid_data, name + ": an XML section of " + std::to_string(xml_length) + " bytes is implausible");
  std::vector<std::uint8_t> xml(static_cast<std::size_t>(xml_length));
  if (Status s = paged->read(e57::logical_of(xml_offset), xml.data(), xml.size()); !s) return s.error();

  xmlDocPtr doc = xmlReadMemory(reinterpret_cast<const char*>(xml.data()), static_cast<int>(xml.size()), "e57.xml", nullptr,
                                XML_PARSE_NONET | XML_PARSE_NOERROR | XML_PARSE_NOWARNING | XML_PARSE_NOCDATA);
  if (doc == nullptr) {
    const xmlError* e = xmlGetLastError();
    std::string why = printable(e != nullptr && e->message != nullptr ? e->message : "unknown error", 160);
    while (!why.empty() && (why.back() == ' ' || why.back() == ';')) why.pop_back();
    return make_error(Errc::parse_error, name + ": the XML section is not well formed (line " + std::to_string(e != nullptr ? e->line : 0) + ": " + why + ")");
  }
  struct DocGuard {
    xmlDocPtr d;
    ~DocGuard() { xmlFreeDoc(d); }
  } guard{doc};
  const XmlError err(name);
  const xmlNode* root = xmlDocGetRootElement(doc);
  if (root == nullptr || std::strcmp(reinterpret_cast<const char*>(root->name), "e57Root") != 0) return err.at("root", "the root element is not e57Root");

  E57Reader reader;
  reader.path_ = path;
  reader.physical_length_ = physical_length;
  reader.layout_ = std::make_unique<Layout>();
  const xmlNode* data3d = child(root, "data3D");
  const auto entries = element_children(data3d);
  for (std::size_t k = 0; k < entries.size(); ++k) {
    const xmlNode* scan = entries[k];
    const std::string where = "data3D[" + std::to_string(k) + "]";
    E57ScanInfo info;
    ScanLayout layout;
    if (const xmlNode* n = child(scan, "name")) info.name = text(n);
    if (const xmlNode* g = child(scan, "guid")) info.guid = text(g);
    if (info.name.empty()) info.name = "scan " + std::to_string(k);
    info.name = printable(info.name, 80);  // it is shown in messages and session.json
    auto pose = pose_of(scan, err, where);
    if (!pose) return std::move(pose).error();
    info.T_world_scan = *pose;
    const xmlNode* points = child(scan, "points");
    if (points == nullptr || type_of(points) != "CompressedVector") return err.at(where, "has no points of type CompressedVector");
    auto offset = attribute(points, "fileOffset"), count = attribute(points, "recordCount");
    if (!offset || !count) return err.at(where + "/points", "fileOffset or recordCount missing");
    auto o = parse_int(*offset, err, where + "/points@fileOffset"), c = parse_int(*count, err, where + "/points@recordCount");
    if (!o) return std::move(o).error();
    if (!c) return std::move(c).error();
    if (*o < 0 || *c < 0 || static_cast<std::uint64_t>(*o) + e57::kSectionHeaderSize > physical_length) {
      return err.at(where + "/points", "fileOffset " + std::to_string(*o) + " / recordCount " + std::to_string(*c) + " out of the file");
    }
    layout.file_offset = static_cast<std::uint64_t>(*o);
    layout.records = static_cast<std::uint64_t>(*c);
    info.records = layout.records;
    const xmlNode* codecs = child(points, "codecs");
    if (!element_children(codecs).empty()) return err.at(where + "/points/codecs", "only the default bitPackCodec is supported");
    const xmlNode* prototype = child(points, "prototype");
    const auto fields = element_children(prototype);
    if (fields.empty()) return err.at(where + "/points/prototype", "no fields");
    for (const xmlNode* f : fields) {
      auto spec = field_spec(f, err, where + "/points/prototype/" + printable(reinterpret_cast<const char*>(f->name)));
      if (!spec) return std::move(spec).error();
      info.fields.push_back(spec->name);
      layout.fields.push_back(std::move(spec).value());
    }
    auto has = [&](const char* n) { return std::find(info.fields.begin(), info.fields.end(), n) != info.fields.end(); };
    info.cartesian = has("cartesianX") && has("cartesianY") && has("cartesianZ");
    info.spherical = has("sphericalRange") && has("sphericalAzimuth") && has("sphericalElevation");
    info.intensity = has("intensity");
    info.colour = has("colorRed") && has("colorGreen") && has("colorBlue");
    if (!info.cartesian && !info.spherical) return err.at(where + "/points/prototype", "neither cartesianX/Y/Z nor sphericalRange/Azimuth/Elevation");
    if (const xmlNode* limits = child(scan, "intensityLimits")) {
      auto lo = optional_number(limits, "intensityMinimum", err, where + "/intensityLimits");
      auto hi = optional_number(limits, "intensityMaximum", err, where + "/intensityLimits");
      if (!lo) return std::move(lo).error();
      if (!hi) return std::move(hi).error();
      layout.intensity_minimum = *lo;
      layout.intensity_maximum = *hi;
    }
    if (const xmlNode* limits = child(scan, "colorLimits")) {
      auto hi = optional_number(limits, "colorRedMaximum", err, where + "/colorLimits");
      if (!hi) return std::move(hi).error();
      layout.colour_maximum = *hi;
    }
    reader.scans_.push_back(std::move(info));
    reader.layout_->scans.push_back(std::move(layout));
  }
  return reader;
}

Result<PointCloud> E57Reader::read_scan(std::size_t k, const E57ReadOptions& options, E57ScanCounts* counts) const {
  PointCloud all;
  if (k < scans_.size()) all.reserve(static_cast<std::size_t>(std::min<std::uint64_t>(scans_[k].records, std::uint64_t{1} << 28)));
  Status s = read_scan_chunks(k, options, [&](const PointCloud& chunk) -> Status {
    all.points.insert(all.points.end(), chunk.points.begin(), chunk.points.end());
    all.intensity.insert(all.intensity.end(), chunk.intensity.begin(), chunk.intensity.end());
    return {};
  }, counts, std::size_t{1} << 16);
  if (!s) return s.error();
  return all;
}

Status E57Reader::read_scan_chunks(std::size_t k, const E57ReadOptions& options, const ChunkSink& sink, E57ScanCounts* counts_out,
                                   std::size_t chunk_points) const {
  const std::string name = path_.string();
  if (k >= scans_.size()) return make_error(Errc::invalid_argument, name + ": no scan " + std::to_string(k) + " (the file has " + std::to_string(scans_.size()) + ")");
  const ScanLayout& L = layout_->scans[k];
  const std::string where = name + ": scan " + std::to_string(k) + " ('" + scans_[k].name + "')";
  auto paged = e57::PagedReader::open(path_);
  if (!paged) return std::move(paged).error();
  if (!e57::is_data_byte(L.file_offset)) return make_error(Errc::invalid_data, where + ": its binary section starts on a CRC, not on data");
  const std::uint64_t start = e57::logical_of(L.file_offset);
  std::uint8_t h[e57::kSectionHeaderSize];
  if (Status s = paged->read(start, h, sizeof h); !s) return s.error();
  if (h[0] != e57::kCompressedVectorSection) return make_error(Errc::invalid_data, where + ": section id " + std::to_string(h[0]) + " is not a compressed vector (1)");
  const std::uint64_t section_length = le_u64(h + 8), data_offset = le_u64(h + 16);
  const std::uint64_t end = start + section_length;
  if (section_length < e57::kSectionHeaderSize || end > paged->logical_length() || end < start) {
    return make_error(Errc::invalid_data, where + ": its section length " + std::to_string(section_length) + " reaches beyond the file");
  }
  if (!e57::is_data_byte(data_offset) || e57::logical_of(data_offset) < start + e57::kSectionHeaderSize || e57::logical_of(data_offset) > end) {
    return make_error(Errc::invalid_data, where + ": its first data packet (offset " + std::to_string(data_offset) + ") is outside its section");
  }
  const std::vector<FieldSpec>& F = L.fields;
  auto index_of = [&](const char* n) -> int {
    for (std::size_t i = 0; i < F.size(); ++i) {
      if (F[i].name == n) return static_cast<int>(i);
    }
    return -1;
  };
  const bool cartesian = scans_[k].cartesian;
  const int x = index_of(cartesian ? "cartesianX" : "sphericalRange"), y = index_of(cartesian ? "cartesianY" : "sphericalAzimuth"),
            z = index_of(cartesian ? "cartesianZ" : "sphericalElevation");
  const int invalid = index_of(cartesian ? "cartesianInvalidState" : "sphericalInvalidState");
  const int intensity = index_of("intensity"), red = index_of("colorRed"), green = index_of("colorGreen"), blue = index_of("colorBlue");
  const int intensity_invalid = index_of("isIntensityInvalid");
  double i_lo = 0.0, i_hi = 1.0;
  if (intensity >= 0) {
    i_lo = L.intensity_minimum.value_or(F[static_cast<std::size_t>(intensity)].low().value_or(0.0));
    i_hi = L.intensity_maximum.value_or(F[static_cast<std::size_t>(intensity)].high().value_or(1.0));
  }
  const double c_hi = red >= 0 ? L.colour_maximum.value_or(F[static_cast<std::size_t>(red)].high().value_or(255.0)) : 255.0;
  const bool grey_from_colour = intensity < 0 && red >= 0 && green >= 0 && blue >= 0;

  PointCloud cloud;
  chunk_points = std::max<std::size_t>(chunk_points, 1);
  cloud.reserve(static_cast<std::size_t>(std::min<std::uint64_t>(L.records, chunk_points)));
  E57ScanCounts counts;
  std::vector<FieldStream> streams(F.size());
  std::vector<std::vector<double>> columns(F.size());
  std::vector<std::uint8_t> packet;
  std::uint64_t position = e57::logical_of(data_offset);
  const double scale = options.scale_to_m;
  while (counts.records < L.records) {
    if (position + 4 > end) {
      return make_error(Errc::invalid_data, where + ": its section ends after " + std::to_string(counts.records) + " of the " +
                                                std::to_string(L.records) + " records it promises");
    }
    std::uint8_t ph[4];
    if (Status s = paged->read(position, ph, 4); !s) return s.error();
    const std::uint64_t length = static_cast<std::uint64_t>(le_u16(ph + 2)) + 1;
    if (length < 4 || position + length > end) {
      return make_error(Errc::invalid_data, where + ": the packet at logical byte " + std::to_string(position) + " (" + std::to_string(length) +
                                                " bytes) runs past its section");
    }
    if (ph[0] == e57::kDataPacket) {
      packet.resize(static_cast<std::size_t>(length));
      if (Status s = paged->read(position, packet.data(), packet.size()); !s) return s.error();
      if (length < e57::kDataPacketHeaderSize) return make_error(Errc::invalid_data, where + ": a data packet of " + std::to_string(length) + " bytes has no room for its header");
      const std::size_t count = le_u16(packet.data() + 4);
      if (count != F.size()) {
        return make_error(Errc::invalid_data, where + ": a data packet carries " + std::to_string(count) + " byte streams, the prototype has " +
                                                  std::to_string(F.size()) + " fields");
      }
      std::size_t at = e57::kDataPacketHeaderSize + 2 * count;
      if (at > packet.size()) return make_error(Errc::invalid_data, where + ": a data packet's stream lengths run past it");
      std::vector<std::size_t> lengths(count);
      std::size_t total = at;
      for (std::size_t i = 0; i < count; ++i) {
        lengths[i] = le_u16(packet.data() + e57::kDataPacketHeaderSize + 2 * i);
        total += lengths[i];
      }
      if (total > packet.size()) {
        return make_error(Errc::invalid_data, where + ": a data packet's streams (" + std::to_string(total) + " bytes) are longer than the packet (" +
                                                  std::to_string(packet.size()) + ")");
      }
      for (std::size_t i = 0; i < count; ++i) {
        streams[i].bytes.insert(streams[i].bytes.end(), packet.begin() + static_cast<std::ptrdiff_t>(at),
                                packet.begin() + static_cast<std::ptrdiff_t>(at + lengths[i]));
        at += lengths[i];
      }
      for (std::size_t i = 0; i < count; ++i) {
        // Streams that run far ahead of the others would hold the whole scan in memory.
        if (streams[i].bytes.size() > (std::size_t{64} << 20)) {
          return make_error(Errc::invalid_data, where + ": field " + F[i].name + " runs more than 64 MiB ahead of the other fields' streams");
        }
      }
      std::uint64_t n = L.records - counts.records;
      for (std::size_t i = 0; i < F.size(); ++i) n = std::min(n, streams[i].available(F[i]));
      // Column by column (tight loops per field), then the records.
      for (std::size_t i = 0; i < F.size(); ++i) {
        columns[i].resize(static_cast<std::size_t>(n));
        streams[i].take(F[i], static_cast<std::size_t>(n), columns[i].data());
      }
      auto col = [&](int i) { return i >= 0 ? columns[static_cast<std::size_t>(i)].data() : nullptr; };
      const double *cx = col(x), *cy = col(y), *cz = col(z), *cinv = col(invalid), *ci = col(intensity), *cii = col(intensity_invalid);
      const double *cr = col(red), *cg = col(green), *cb = col(blue);
      for (std::size_t r = 0; r < static_cast<std::size_t>(n); ++r) {
        if (cinv != nullptr && cinv[r] != 0.0) {
          ++counts.invalid;
          continue;
        }
        Eigen::Vector3d p(cx[r], cy[r], cz[r]);
        if (!cartesian) {
          const double range = p.x(), azimuth = p.y(), elevation = p.z();
          p = Eigen::Vector3d(range * std::cos(elevation) * std::cos(azimuth), range * std::cos(elevation) * std::sin(azimuth), range * std::sin(elevation));
        }
        p *= scale;
        if (!p.allFinite() || p.cwiseAbs().maxCoeff() > 1e7) {
          ++counts.non_finite;
          continue;
        }
        double value = 0.5;
        if (ci != nullptr && !(cii != nullptr && cii[r] != 0.0)) {
          value = i_hi > i_lo ? (ci[r] - i_lo) / (i_hi - i_lo) : 0.5;
        } else if (grey_from_colour && c_hi > 0.0) {
          value = (cr[r] + cg[r] + cb[r]) / (3.0 * c_hi);
        }
        cloud.push_back(p.cast<float>(), static_cast<float>(std::clamp(std::isfinite(value) ? value : 0.5, 0.0, 1.0)));
      }
      counts.records += n;
      for (auto& s : streams) s.compact();
      if (cloud.size() >= chunk_points) {
        if (Status s = sink(cloud); !s) return s;
        cloud.points.clear();
        cloud.intensity.clear();
      }
    } else if (ph[0] != e57::kIndexPacket && ph[0] != e57::kEmptyPacket) {
      return make_error(Errc::invalid_data, where + ": unknown packet type " + std::to_string(ph[0]) + " at logical byte " + std::to_string(position));
    }
    position += length;
  }
  if (!cloud.empty()) {
    if (Status s = sink(cloud); !s) return s;
  }
  if (counts_out != nullptr) *counts_out = counts;
  return {};
}

}  // namespace tlsbim
