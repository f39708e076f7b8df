#include "export_checks.hpp"

#include <gtest/gtest.h>

#include <chrono>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <regex>

#include "ifc_readers.hpp"
#include "tlsbim/common/file_io.hpp"
#include "tlsbim/processing/model_io.hpp"

namespace tlsbim::test {

namespace fs = std::filesystem;

void expect_ifc_of_model_dir(const fs::path& dir) {
  const fs::path file = dir / "model.ifc";
  ASSERT_TRUE(fs::is_regular_file(file)) << file;
  auto model = proc::read_model_json(dir / "model.json");
  ASSERT_TRUE(model.ok()) << model.error().message;
  auto doc = read_json(dir / "model.json");
  ASSERT_TRUE(doc.ok());
  std::vector<proc::IfcFurnitureItem> furniture((*doc)["furniture"].size());
  ExpectedIfc e = expected_ifc(*model, furniture);
  const IfcppRead ifcpp = read_with_ifcpp(file);
  EXPECT_EQ(ifcpp.problems, 0) << ifcpp.output.substr(0, 2000);
  const WebIfcRead web = read_with_web_ifc(file);
  ASSERT_EQ(web.exit_code, 0) << web.stderr_text;
  EXPECT_TRUE(web.messages.empty()) << web.messages.front();
  for (const auto& [type, n] : e.counts) {
    EXPECT_EQ(ifcpp.counts.count(type) ? ifcpp.counts.at(type) : 0, n) << dir << ": " << type << " by IFC++";
    EXPECT_EQ(web.counts.count(upper(type)) ? web.counts.at(upper(type)) : 0, n) << dir << ": " << type << " by web-ifc";
  }
  for (const auto& p : web.products) EXPECT_GT(p.triangles, 0) << dir << ": " << p.type << " " << p.name << " has no geometry";
  std::printf("%s: model.ifc %ju bytes, %d walls, %d openings, %d furniture; IFC++ %d problems, web-ifc %zu messages\n", dir.c_str(),
              static_cast<std::uintmax_t>(fs::file_size(file)), e.counts["IfcWall"], e.counts["IfcOpeningElement"], e.counts["IfcFurniture"],
              ifcpp.problems, web.messages.size());
}

void expect_report_of_model_dir(const fs::path& dir, double* render_seconds) {
  const fs::path report = fs::absolute(dir / "report.html");
  ASSERT_TRUE(fs::is_regular_file(report)) << report;
  EXPECT_LE(fs::file_size(report), 5'000'000u) << "the report must stay under 5 MB";
  ASSERT_EQ(std::system((std::string(TLSBIM_CHROMIUM) + " --version > /dev/null 2>&1").c_str()), 0) << "chromium (" << TLSBIM_CHROMIUM << ") is missing: run scripts/setup.sh";
  const fs::path png = dir / "report.png", dom = dir / "report.dom.html", profile = dir / "chromium-profile";
  const std::string chromium = std::string(TLSBIM_CHROMIUM) + " --headless --no-sandbox --disable-gpu --no-first-run --user-data-dir=" + profile.string() +
                               " --window-size=1400,2400 ";
  const auto t0 = std::chrono::steady_clock::now();
  ASSERT_EQ(std::system((chromium + "--screenshot=" + png.string() + " file://" + report.string() + " > " + (dir / "chromium.log").string() + " 2>&1").c_str()), 0)
      << slurp(dir / "chromium.log");
  const double chromium_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  ASSERT_EQ(std::system((chromium + "--dump-dom file://" + report.string() + " > " + dom.string() + " 2> " + (dir / "chromium.log").string()).c_str()), 0)
      << slurp(dir / "chromium.log");

  // Not blank: a good share of the pixels is not the page's white, in more than a few colours.
  const cv::Mat shot = cv::imread(png.string(), cv::IMREAD_COLOR);
  ASSERT_FALSE(shot.empty()) << png;
  std::size_t inked = 0;
  std::set<int> colours;
  for (int r = 0; r < shot.rows; ++r) {
    for (int c = 0; c < shot.cols; ++c) {
      const cv::Vec3b p = shot.at<cv::Vec3b>(r, c);
      if (p[0] < 235 || p[1] < 235 || p[2] < 235) ++inked;
      colours.insert((p[0] >> 4) << 8 | (p[1] >> 4) << 4 | (p[2] >> 4));
    }
  }
  const double share = static_cast<double>(inked) / static_cast<double>(shot.total());
  EXPECT_GT(share, 0.05) << png << " looks blank";
  EXPECT_GT(colours.size(), 20u) << png;

  // The rendered DOM: one plan element per wall, and the tables' numbers are metrics.json's.
  const std::string page = slurp(dom);
  auto model = read_json(dir / "model.json");
  ASSERT_TRUE(model.ok());
  std::size_t walls = 0;
  for (std::size_t at = page.find("class=\"wall\""); at != std::string::npos; at = page.find("class=\"wall\"", at + 1)) ++walls;
  std::size_t observed = 0, boundaries = 0;
  for (const auto& w : (*model)["walls"]) observed += w.value("observed", true);
  for (std::size_t at = page.find("class=\"boundary\""); at != std::string::npos; at = page.find("class=\"boundary\"", at + 1)) ++boundaries;
  EXPECT_EQ(walls, observed) << "plan elements vs model.json's observed walls";
  EXPECT_EQ(boundaries, (*model)["walls"].size() - observed) << "dashed plan lines vs model.json's unobserved boundaries";
  auto metrics = read_json(dir / "metrics.json");
  ASSERT_TRUE(metrics.ok());
  const std::regex cell("<td data-metric=\"([a-z_]+)\\.([A-Za-z_]+)\">([^<]*)</td>");
  std::size_t checked = 0;
  for (auto it = std::sregex_iterator(page.begin(), page.end(), cell); it != std::sregex_iterator(); ++it) {
    const std::string block = (*it)[1], key = (*it)[2], shown = (*it)[3];
    ASSERT_TRUE((*metrics)[block].contains(key)) << block << "." << key;
    const double value = (*metrics)[block][key].get<double>();
    const std::size_t decimals = shown.find('.') == std::string::npos ? 0 : shown.size() - shown.find('.') - 1;
    EXPECT_NEAR(std::stod(shown), value, 0.51 * std::pow(10.0, -static_cast<double>(decimals))) << block << "." << key;
    ++checked;
  }
  EXPECT_GE(checked, 8u) << "metric cells in the report";
  std::smatch load;
  double load_ms = -1.0;
  if (std::regex_search(page, load, std::regex("data-load-ms=\"([0-9]+)\""))) load_ms = std::stod(load[1]);
  EXPECT_GE(load_ms, 0.0) << "the page's load handler did not run";
  if (render_seconds) *render_seconds = load_ms / 1000.0;
  for (const char* table : {"id=\"walls\"", "id=\"openings\"", "id=\"registration\"", "id=\"timing\""}) EXPECT_NE(page.find(table), std::string::npos) << table;
  std::printf("%s: report.html %ju bytes, %zu wall elements, %zu metric cells, %.1f %% inked; loaded in %.0f ms (Chromium's clock), %.2f s with the browser's start\n",
              dir.c_str(), static_cast<std::uintmax_t>(fs::file_size(report)), walls, checked, 100 * share, load_ms, chromium_seconds);
}

}  // namespace tlsbim::test
