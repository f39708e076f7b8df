#include "tlsbim/evaluation/report.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <opencv2/imgproc.hpp>
#include <sstream>

#include "image_files.hpp"
#include "tlsbim/common/file_io.hpp"

namespace tlsbim::eval {
namespace {

using nlohmann::json;
namespace fs = std::filesystem;

std::string escape(const std::string& s) {
  std::string out;
  for (const char c : s) {
    switch (c) {
      case '&': out += "&amp;"; break;
      case '<': out += "&lt;"; break;
      case '>': out += "&gt;"; break;
      case '"': out += "&quot;"; break;
      default: out += c;
    }
  }
  return out;
}

std::string num(double x, int decimals = 2) {
  if (!std::isfinite(x)) return "–";
  char b[48];
  std::snprintf(b, sizeof b, "%.*f", decimals, x);
  return b;
}

double get(const json& j, const char* key, double fallback = NAN) {
  return j.is_object() && j.contains(key) && j[key].is_number() ? j[key].get<double>() : fallback;
}
std::string text_of(const json& j, const char* key) {
  if (!j.is_object() || !j.contains(key)) return "";
  return j[key].is_string() ? j[key].get<std::string>() : j[key].dump();
}

std::string base64(const std::vector<unsigned char>& bytes) {
  static const char* a = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  std::size_t i = 0;
  for (; i + 2 < bytes.size(); i += 3) {
    const unsigned v = (unsigned{bytes[i]} << 16) | (unsigned{bytes[i + 1]} << 8) | bytes[i + 2];
    out += a[(v >> 18) & 63], out += a[(v >> 12) & 63], out += a[(v >> 6) & 63], out += a[v & 63];
  }
  if (i + 1 == bytes.size()) {
    const unsigned v = unsigned{bytes[i]} << 16;
    out += a[(v >> 18) & 63], out += a[(v >> 12) & 63], out += "==";
  } else if (i + 2 == bytes.size()) {
    const unsigned v = (unsigned{bytes[i]} << 16) | (unsigned{bytes[i + 1]} << 8);
    out += a[(v >> 18) & 63], out += a[(v >> 12) & 63], out += a[(v >> 6) & 63], out += '=';
  }
  return out;
}

// The image scaled to max_width (nearest neighbour keeps the error map's cells crisp) as a JPEG data URI.
std::string data_uri(const std::string& png, int max_width) {
  auto decoded = decode_png({reinterpret_cast<const std::uint8_t*>(png.data()), png.size()}, "image");
  if (!decoded) return "";
  cv::Mat image = std::move(decoded).value();
  if (image.cols > max_width) {
    cv::resize(image, image, cv::Size(max_width, std::max(1, image.rows * max_width / image.cols)), 0, 0, cv::INTER_AREA);
  }
  auto jpeg = encode_jpeg(image, 85);
  if (!jpeg) return "";
  return "data:image/jpeg;base64," + base64(*jpeg);
}

// World (x, y) -> SVG (x right, y down) over the model's bounding box.
struct PlanFrame {
  double x0 = 0, y1 = 0, scale = 50, margin = 30;
  double width = 800, height = 600;
  std::string p(double x, double y) const { return num((x - x0) * scale + margin, 1) + "," + num((y1 - y) * scale + margin, 1); }
  std::string x(double v) const { return num((v - x0) * scale + margin, 1); }
  std::string y(double v) const { return num((y1 - v) * scale + margin, 1); }
};

Eigen::Vector2d xy(const json& j) { return {j.at(0).get<double>(), j.at(1).get<double>()}; }

std::vector<Eigen::Vector3d> stations_of(const json& poses) {
  std::vector<Eigen::Vector3d> out;  // x, y, index
  if (!poses.is_object() || !poses.contains("stations")) return out;
  for (const auto& s : poses["stations"]) {
    if (s.contains("registered") && !s["registered"].get<bool>()) continue;
    if (!s.contains("T_world_scan") || s["T_world_scan"].size() != 16) continue;
    out.push_back({s["T_world_scan"][3].get<double>(), s["T_world_scan"][7].get<double>(), s.value("index", 0.0)});
  }
  return out;
}

std::string plan_svg(const ReportInputs& in, std::size_t& walls_drawn) {
  const json& m = in.model;
  const auto stations = stations_of(in.poses);
  Eigen::Vector2d lo(1e300, 1e300), hi(-1e300, -1e300);
  auto grow = [&](const Eigen::Vector2d& p) { lo = lo.cwiseMin(p), hi = hi.cwiseMax(p); };
  for (const auto& w : m.value("walls", json::array())) grow(xy(w["start"])), grow(xy(w["end"]));
  for (const auto& s : stations) grow(s.head<2>());
  if (lo.x() > hi.x()) lo = {0, 0}, hi = {1, 1};
  PlanFrame f;
  f.x0 = lo.x(), f.y1 = hi.y();
  const double extent = std::max({hi.x() - lo.x(), hi.y() - lo.y(), 1.0});
  f.scale = 900.0 / extent;
  f.width = (hi.x() - lo.x()) * f.scale + 2 * f.margin, f.height = (hi.y() - lo.y()) * f.scale + 2 * f.margin;
  std::ostringstream s;
  s << "<svg id=\"plan\" xmlns=\"http://www.w3.org/2000/svg\" width=\"" << num(f.width, 0) << "\" height=\"" << num(f.height, 0)
    << "\" viewBox=\"0 0 " << num(f.width, 0) << " " << num(f.height, 0) << "\">\n";
  s << "<rect width=\"100%\" height=\"100%\" fill=\"#fff\"/>\n";
  for (const auto& r : m.value("levels", json::array()).empty() ? json::array() : m["levels"][0].value("rooms", json::array())) {
    std::string points;
    for (const auto& p : r["outline"]) points += f.p(p[0].get<double>(), p[1].get<double>()) + " ";
    s << "<polygon class=\"room\" points=\"" << points << "\" fill=\"#f4f1ea\" stroke=\"none\"><title>" << escape(text_of(r, "id")) << ", "
      << num(get(r, "area_m2"), 1) << " m²</title></polygon>\n";
  }
  for (const auto& w : m.value("walls", json::array())) {
    const auto a = xy(w["start"]), b = xy(w["end"]);
    if (!w.value("observed", true)) {
      s << "<line class=\"boundary\" data-id=\"" << escape(text_of(w, "id")) << "\" x1=\"" << f.x(a.x()) << "\" y1=\"" << f.y(a.y())
        << "\" x2=\"" << f.x(b.x()) << "\" y2=\"" << f.y(b.y()) << "\" stroke=\"#999\" stroke-width=\"2\" stroke-dasharray=\"8 6\"><title>"
        << escape(text_of(w, "id")) << ": unobserved boundary, the data ends here (not a wall)</title></line>\n";
      continue;
    }
    s << "<line class=\"wall\" data-id=\"" << escape(text_of(w, "id")) << "\" x1=\"" << f.x(a.x()) << "\" y1=\"" << f.y(a.y()) << "\" x2=\"" << f.x(b.x())
      << "\" y2=\"" << f.y(b.y()) << "\" stroke=\"#222\" stroke-width=\"4\"><title>" << escape(text_of(w, "id")) << ": δ " << num(100 * get(w, "delta"))
      << " cm</title></line>\n";
    ++walls_drawn;
  }
  std::map<std::string, json> walls_by_id;
  for (const auto& w : m.value("walls", json::array())) walls_by_id[text_of(w, "id")] = w;
  for (const auto& o : m.value("openings", json::array())) {
    const auto w = walls_by_id.find(text_of(o, "wall"));
    if (w == walls_by_id.end()) continue;
    const auto a = xy(w->second["start"]), b = xy(w->second["end"]);
    const Eigen::Vector2d d = (b - a).normalized();
    const double u0 = get(o["rectangle"], "u"), u1 = u0 + get(o["rectangle"], "width");
    const Eigen::Vector2d p = a + d * u0, q = a + d * u1;
    const std::string type = text_of(o, "type");
    const char* colour = type == "door" ? "#b5651d" : type == "window" ? "#1e90ff" : "#999";
    s << "<line class=\"opening\" data-id=\"" << escape(text_of(o, "id")) << "\" x1=\"" << f.x(p.x()) << "\" y1=\"" << f.y(p.y()) << "\" x2=\"" << f.x(q.x())
      << "\" y2=\"" << f.y(q.y()) << "\" stroke=\"" << colour << "\" stroke-width=\"7\"><title>" << escape(text_of(o, "id")) << " " << escape(type) << " "
      << num(get(o["rectangle"], "width")) << " x " << num(get(o["rectangle"], "height")) << " m</title></line>\n";
  }
  for (const auto& c : m.value("columns", json::array())) {
    const auto p = xy(c["center"]);
    if (text_of(c, "shape") == "circle") {
      s << "<circle class=\"column\" cx=\"" << f.x(p.x()) << "\" cy=\"" << f.y(p.y()) << "\" r=\"" << num(get(c, "radius") * f.scale, 1)
        << "\" fill=\"#555\"><title>" << escape(text_of(c, "id")) << "</title></circle>\n";
    } else {
      const double yaw = get(c, "yaw_deg", 0) * M_PI / 180.0, sx = c["size"][0].get<double>() / 2, sy = c["size"][1].get<double>() / 2;
      std::string points;
      for (const auto& [i, j] : std::vector<std::pair<double, double>>{{-1, -1}, {1, -1}, {1, 1}, {-1, 1}}) {
        points += f.p(p.x() + std::cos(yaw) * i * sx - std::sin(yaw) * j * sy, p.y() + std::sin(yaw) * i * sx + std::cos(yaw) * j * sy) + " ";
      }
      s << "<polygon class=\"column\" points=\"" << points << "\" fill=\"#555\"><title>" << escape(text_of(c, "id")) << "</title></polygon>\n";
    }
  }
  // Furniture footprints with their FM ids; from each one a dashed line to the station that read its tag loudest.
  std::map<std::string, std::pair<int, double>> loudest;  // tag -> station index, RSSI
  if (in.session.is_object()) {
    for (const auto& st : in.session.value("stations", json::array())) {
      for (const auto& r : st.value("tag_reads", json::array())) {
        const std::string tag = text_of(r, "tag");
        const double rssi = get(r, "rssi_dbm", -200);
        if (!loudest.count(tag) || rssi > loudest[tag].second) loudest[tag] = {st.value("index", 0), rssi};
      }
    }
  }
  for (const auto& item : m.value("furniture", json::array())) {
    const std::string id = text_of(item, "fm_id");
    const auto fp = in.furniture_footprints.find(id);
    Eigen::Vector2d centre(item["T_world_item"][3].get<double>(), item["T_world_item"][7].get<double>());
    if (fp != in.furniture_footprints.end() && !fp->second.empty()) {
      std::string points;
      for (const auto& p : fp->second) points += f.p(p.x(), p.y()) + " ";
      s << "<polygon class=\"furniture\" data-id=\"" << escape(id) << "\" points=\"" << points << "\" fill=\"#8fbc8f\" fill-opacity=\"0.6\" stroke=\"#2e8b57\"><title>"
        << escape(id) << " " << escape(text_of(item, "model")) << ", d " << num(get(item, "d_cm")) << " cm, P " << num(get(item, "P_pct"), 1) << " %</title></polygon>\n";
    }
    const auto heard = loudest.find(text_of(item, "tag"));
    if (heard != loudest.end()) {
      for (const auto& st : stations) {
        if (static_cast<int>(st.z()) != heard->second.first) continue;
        s << "<line class=\"tag-read\" x1=\"" << f.x(st.x()) << "\" y1=\"" << f.y(st.y()) << "\" x2=\"" << f.x(centre.x()) << "\" y2=\"" << f.y(centre.y())
          << "\" stroke=\"#2e8b57\" stroke-width=\"1\" stroke-dasharray=\"4 3\"><title>tag " << escape(heard->first) << " read loudest at station "
          << heard->second.first << " (" << num(heard->second.second, 0) << " dBm)</title></line>\n";
      }
    }
    s << "<text class=\"fm-id\" x=\"" << f.x(centre.x()) << "\" y=\"" << f.y(centre.y()) << "\" font-size=\"11\" text-anchor=\"middle\" fill=\"#1b4d2e\">"
      << escape(id) << "</text>\n";
  }
  // The robot's path through the stations in the order it scanned them, and the stations.
  if (stations.size() > 1) {
    std::vector<Eigen::Vector3d> ordered = stations;
    std::sort(ordered.begin(), ordered.end(), [](const auto& a, const auto& b) { return a.z() < b.z(); });
    std::string points;
    for (const auto& st : ordered) points += f.p(st.x(), st.y()) + " ";
    s << "<polyline class=\"path\" points=\"" << points << "\" fill=\"none\" stroke=\"#c0392b\" stroke-width=\"1.5\" stroke-dasharray=\"6 4\"/>\n";
  }
  for (const auto& st : stations) {
    s << "<circle class=\"station\" cx=\"" << f.x(st.x()) << "\" cy=\"" << f.y(st.y()) << "\" r=\"8\" fill=\"#c0392b\"/><text x=\"" << f.x(st.x()) << "\" y=\""
      << num((f.y1 - st.y()) * f.scale + f.margin + 4, 1) << "\" font-size=\"10\" text-anchor=\"middle\" fill=\"#fff\">" << static_cast<int>(st.z()) << "</text>\n";
  }
  s << "</svg>\n";
  return s.str();
}

// A metric cell: the number as text, the metrics.json key in data-metric for whoever checks it.
std::string cell(const json& block, const char* key, const std::string& path, int decimals = 2) {
  return "<td data-metric=\"" + path + "." + key + "\">" + num(get(block, key), decimals) + "</td>";
}

// "<p>m of n true walls matched, k missed, f false.</p>"
std::string counts(const json& block, const char* what) {
  std::ostringstream s;
  s << "<p>" << block.value("matched", 0) << " of " << block.value("gt", 0) << " " << what << " matched, " << block.value("missed", 0) << " missed, "
    << block.value("false", 0) << " false.</p>\n";
  return s.str();
}

std::string tables(const ReportInputs& in) {
  std::ostringstream s;
  const json& mt = in.metrics;
  if (!mt.is_object()) {
    s << "<p>No ground truth: the tables beside the paper's need a simulated site (metrics.json).</p>\n";
    return s.str();
  }
  if (mt.contains("walls")) {
    const json& w = mt["walls"];
    s << "<h2>Walls (paper Table 2)</h2>\n" << counts(w, "true walls") << "<table id=\"walls\"><tr><th></th><th>δ cm</th><th>α °</th><th>d<sub>h</sub> cm</th><th>d<sub>w</sub> cm</th></tr>\n";
    for (const auto& r : w.value("per_wall", json::array())) {
      s << "<tr><td>" << escape(text_of(r, "gt")) << " = " << escape(text_of(r, "model")) << "</td><td>" << num(get(r, "delta_cm")) << "</td><td>"
        << num(get(r, "alpha_deg")) << "</td><td>" << num(get(r, "dh_cm")) << "</td><td>" << num(get(r, "dw_cm")) << "</td></tr>\n";
    }
    s << "<tr class=\"mean\"><td>ours, mean</td>" << cell(w, "delta_cm_mean", "walls") << cell(w, "alpha_deg_mean", "walls") << cell(w, "dh_cm_mean", "walls")
      << cell(w, "dw_cm_mean", "walls") << "</tr>\n<tr class=\"paper\"><td>paper, mean</td><td>0.84</td><td>0.77</td><td>0.80</td><td>1.29</td></tr></table>\n";
  }
  if (mt.contains("openings")) {
    const json& o = mt["openings"];
    s << "<h2>Openings (paper Table 3)</h2>\n" << counts(o, "true openings") << "<table id=\"openings\"><tr><th></th><th>type</th><th>d<sub>c</sub> cm</th><th>d<sub>h</sub> cm</th><th>d<sub>w</sub> cm</th></tr>\n";
    for (const auto& r : o.value("per_opening", json::array())) {
      s << "<tr><td>" << escape(text_of(r, "gt")) << " = " << escape(text_of(r, "model")) << "</td><td>" << escape(text_of(r, "type")) << " " << escape(text_of(r, "state"))
        << "</td><td>" << num(get(r, "dc_cm")) << "</td><td>" << num(get(r, "dh_cm")) << "</td><td>" << num(get(r, "dw_cm")) << "</td></tr>\n";
    }
    s << "<tr class=\"mean\"><td>ours, mean</td><td></td>" << cell(o, "dc_cm_mean", "openings") << cell(o, "dh_cm_mean", "openings") << cell(o, "dw_cm_mean", "openings")
      << "</tr>\n<tr class=\"paper\"><td>paper, mean</td><td></td><td>14.54</td><td>0.67</td><td>30.00</td></tr></table>\n";
  }
  if (mt.contains("furniture")) {
    const json& fu = mt["furniture"];
    s << "<h2>Furniture (paper Table 4)</h2>\n" << counts(fu, "items") << "<table id=\"furniture\"><tr><th>FM id</th><th>class</th><th>d cm</th><th>P %</th><th>μ °</th><th>t cm</th></tr>\n";
    for (const auto& r : fu.value("per_item", json::array())) {
      s << "<tr><td>" << escape(text_of(r, "fm_id")) << "</td><td>" << escape(text_of(r, "class")) << "</td><td>" << num(get(r, "d_cm")) << "</td><td>"
        << num(get(r, "P_pct"), 1) << "</td><td>" << num(get(r, "mu_deg")) << "</td><td>" << num(get(r, "t_cm")) << "</td></tr>\n";
    }
    s << "<tr class=\"mean\"><td>ours, mean</td><td></td>" << cell(fu, "d_cm_mean", "furniture") << cell(fu, "P_pct_mean", "furniture", 1)
      << cell(fu, "mu_deg_mean", "furniture") << cell(fu, "t_cm_mean", "furniture")
      << "</tr>\n<tr class=\"paper\"><td>paper, mean</td><td></td><td>1.45</td><td>87.5</td><td>4.43</td><td>1.56</td></tr></table>\n";
  }
  if (mt.contains("registration")) {
    const json& r = mt["registration"];
    s << "<h2>Registration per station</h2>\n<p>" << r.value("registered", 0) << " of " << r.value("stations", 0) << " stations registered; anchor station "
      << text_of(r, "anchor") << ".</p>\n<table id=\"registration\"><tr><th>station</th><th>registered</th><th>rotation error °</th><th>translation error mm</th></tr>\n";
    for (const auto& st : r.value("per_station", json::array())) {
      s << "<tr><td>" << text_of(st, "index") << "</td><td>" << (st.value("registered", false) ? "yes" : "no") << "</td><td>" << num(get(st, "rot_err_deg"), 4)
        << "</td><td>" << num(get(st, "trans_err_mm")) << "</td></tr>\n";
    }
    s << "<tr class=\"mean\"><td>max</td><td></td>" << cell(r, "rot_err_deg_max", "registration", 4) << cell(r, "trans_err_mm_max", "registration") << "</tr></table>\n";
  }
  if (mt.contains("timing_s")) {
    s << "<h2>Timings per stage</h2>\n<table id=\"timing\"><tr><th>stage</th><th>s</th></tr>\n";
    for (const auto& [stage, seconds] : mt["timing_s"].items()) {
      s << "<tr><td>" << escape(stage) << "</td>" << cell(mt["timing_s"], stage.c_str(), "timing_s") << "</tr>\n";
      (void)seconds;
    }
    s << "</table>\n";
  }
  return s.str();
}

// "a, b, c" of a list of FM ids or of items with an fm_id.
std::string ids_of(const json& list) {
  std::string out;
  for (const auto& item : list) out += (out.empty() ? "" : ", ") + (item.is_string() ? item.get<std::string>() : text_of(item, "fm_id"));
  return out;
}

std::string inventory(const ReportInputs& in) {
  if (!in.inventory.is_object()) return "";
  std::ostringstream s;
  s << "<h2>Inventory</h2>\n<table id=\"inventory\"><tr><th>room</th><th>FM room</th><th>seen</th><th>moved</th><th>in records elsewhere</th></tr>\n";
  const json rooms = in.inventory.value("rooms", json::object());
  for (const auto& [room, r] : rooms.items()) {
    const std::string seen = ids_of(r.value("seen", json::array())), moved = ids_of(r.value("moved", json::array())),
                      elsewhere = ids_of(r.value("elsewhere_in_records", json::array()));
    s << "<tr><td>" << escape(room) << "</td><td>" << escape(text_of(r, "fm_room")) << "</td><td>" << escape(seen) << "</td><td>" << escape(moved) << "</td><td>"
      << escape(elsewhere) << "</td></tr>\n";
  }
  s << "</table>\n";
  const std::string gone = ids_of(in.inventory.value("not_seen_since_last_run", json::array()));
  if (!gone.empty()) s << "<p>Not seen since the last run: " << escape(gone) << ".</p>\n";
  return s.str();
}

std::string gallery(const char* id, const std::vector<ReportImage>& images, int max_width, std::size_t& count) {
  std::ostringstream s;
  s << "<div class=\"gallery\" id=\"" << id << "\">\n";
  for (const auto& im : images) {
    const std::string uri = data_uri(im.png, max_width);
    if (uri.empty()) continue;
    s << "<figure><img alt=\"" << escape(im.name) << "\" src=\"" << uri << "\"/><figcaption>" << escape(im.caption) << "</figcaption></figure>\n";
    ++count;
  }
  s << "</div>\n";
  return s.str();
}

}  // namespace

Result<Report> render_report(const ReportInputs& in) {
  if (!in.model.is_object() || !in.model.contains("walls")) return make_error(Errc::invalid_argument, "report: the model has no 'walls' list");
  Report report;
  std::ostringstream h;
  h << "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>" << escape(in.title) << "</title>\n<style>"
       "body{font-family:sans-serif;margin:24px;color:#222;max-width:1400px}table{border-collapse:collapse;margin:8px 0 20px}"
       "td,th{border:1px solid #ccc;padding:3px 8px;text-align:right}td:first-child{text-align:left}tr.paper td{color:#666;font-style:italic}"
       "tr.mean td{font-weight:bold}.gallery{display:flex;flex-wrap:wrap;gap:10px}figure{margin:0}figcaption{font-size:12px}"
       ".legend span{display:inline-block;margin-right:14px}</style></head><body>\n";
  h << "<h1>" << escape(in.title) << "</h1>\n";
  const json& m = in.model;
  const std::size_t rooms = m.contains("levels") && !m["levels"].empty() ? m["levels"][0].value("rooms", json::array()).size() : 0;
  std::size_t observed = 0;
  for (const auto& w : m["walls"]) observed += w.value("observed", true);
  const std::size_t unobserved = m["walls"].size() - observed;
  h << "<p id=\"summary\">" << rooms << " rooms, " << observed << " walls"
    << (unobserved > 0 ? " (and " + std::to_string(unobserved) + " unobserved boundaries where the data ends)" : std::string()) << ", " << m.value("columns", json::array()).size() << " columns, "
    << m.value("openings", json::array()).size() << " openings, " << m.value("furniture", json::array()).size() << " pieces of furniture; noise σ "
    << num(1000 * m.value("noise_sigma", 0.0), 1) << " mm.</p>\n";
  h << "<h2>Plan</h2>\n<p class=\"legend\"><span style=\"color:#222\">■ wall</span><span style=\"color:#999\">- - unobserved boundary</span><span style=\"color:#b5651d\">■ door</span><span style=\"color:#1e90ff\">■ window</span>"
       "<span style=\"color:#555\">● column</span><span style=\"color:#2e8b57\">■ furniture (FM id), - - tag read loudest at</span><span style=\"color:#c0392b\">● station, - - robot path</span></p>\n";
  h << plan_svg(in, report.walls_in_plan);
  h << tables(in);
  h << inventory(in);
  h << "<h2>Wall error maps (paper Fig. 18)</h2>\n<p>" << escape(in.error_map_legend) << "</p>\n"
    << gallery("error-maps", in.error_maps, in.image_max_width, report.images);
  h << "<h2>Opening images (paper Fig. 8, 19)</h2>\n" << gallery("opening-images", in.opening_images, in.image_max_width, report.images);
  h << "<h2>Not found, and why</h2>\n<ul id=\"notes\">\n";
  for (const auto& n : m.value("notes", json::array())) h << "<li>" << escape(n.is_string() ? n.get<std::string>() : n.dump()) << "</li>\n";
  for (const auto& n : in.extra_notes) h << "<li>" << escape(n) << "</li>\n";
  h << "</ul>\n";
  // The browser's own load time, for whoever checks how heavy the page is (docs/report.md).
  h << "<script>addEventListener('load',()=>{document.body.dataset.loadMs=performance.now().toFixed(0)})</script>\n</body></html>\n";
  report.html = h.str();
  report.bytes = report.html.size();
  return report;
}

Result<Report> write_report(const fs::path& dir, std::map<std::string, std::vector<Eigen::Vector2d>> footprints, std::vector<std::string> extra_notes) {
  ReportInputs in;
  auto model = read_json(dir / "model.json");
  if (!model) return std::move(model).error();
  in.model = std::move(model).value();
  auto optional = [&](const fs::path& p) { auto j = fs::exists(p) ? read_json(p) : Result<json>(json()); return j ? std::move(j).value() : json(); };
  in.metrics = optional(dir / "metrics.json");
  in.poses = optional(dir / "poses.json");
  in.session = optional(dir / "session" / "session.json");
  in.inventory = optional(dir / "inventory.json");
  in.furniture_footprints = std::move(footprints);
  in.extra_notes = std::move(extra_notes);
  const std::string scene = in.metrics.is_object() ? in.metrics.value("scene", "") : in.session.is_object() ? in.session.value("scene", "") : "";
  in.title = "tlsbim survey report" + (scene.empty() ? std::string() : ": " + scene);
  auto images = [](const fs::path& folder, const char* what) {
    std::vector<ReportImage> out;
    if (!fs::is_directory(folder)) return out;
    std::vector<fs::path> files;
    for (const auto& e : fs::directory_iterator(folder)) if (e.path().extension() == ".png") files.push_back(e.path());
    std::sort(files.begin(), files.end());
    for (const auto& f : files) {
      std::ifstream file(f, std::ios::binary);
      std::string bytes((std::istreambuf_iterator<char>(file)), std::istreambuf_iterator<char>());
      std::string name = f.stem().string();
      out.push_back({name, std::string(what) + " " + name, std::move(bytes)});
    }
    return out;
  };
  in.error_maps = images(dir / "error_maps", "wall");
  in.opening_images = images(dir / "opening_images", "wall");
  if (std::ifstream legend(dir / "error_maps" / "legend.txt"); legend) std::getline(legend, in.error_map_legend);
  Result<Report> report = make_error(Errc::invalid_data, "");
  try {
    report = render_report(in);
  } catch (const std::exception& e) {  // a file with a field of another type than its format says
    return make_error(Errc::invalid_data, dir.string() + ": cannot lay out the report from its files: " + e.what());
  }
  if (!report) return report;
  if (Status st = write_file_atomically(dir / "report.html", report->html); !st) return st.error();
  return report;
}

}  // namespace tlsbim::eval
