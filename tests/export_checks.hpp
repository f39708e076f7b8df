// Checks of a model directory's exports (issue 14), run on the demo's outputs by test_cli:
// model.ifc through web-ifc and IFC++, report.html rendered by headless Chromium.
#pragma once

#include <filesystem>
#include <string>

namespace tlsbim::test {

// model.ifc: both readers load it without a problem, with model.json's counts (walls,
// openings, doors, windows, columns, spaces, furniture) and every product with geometry.
void expect_ifc_of_model_dir(const std::filesystem::path& dir);

// report.html: Chromium renders a page that is not blank, whose plan has one element per
// wall of model.json and whose tables hold metrics.json's numbers. `render_seconds` gets
// the page's load time by Chromium's own clock (for the closing note, not asserted).
void expect_report_of_model_dir(const std::filesystem::path& dir, double* render_seconds = nullptr);

}  // namespace tlsbim::test
