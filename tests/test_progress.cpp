#include <gtest/gtest.h>

#include <cstdio>
#include <string>

#include "tlsbim/common/progress.hpp"

namespace tlsbim {
namespace {

std::string read_all(std::FILE* f) {
  std::rewind(f);
  std::string s;
  char buf[512];
  while (std::size_t n = std::fread(buf, 1, sizeof buf, f)) s.append(buf, n);
  return s;
}

TEST(Progress, LineShowsCountPercentRateAndEta) {
  const std::string line = ProgressReporter::format_line("station 2/5", 500, 1000, 2.0, "rays", 10);
  EXPECT_EQ(line, "station 2/5 [#####.....]  50% 500/1000 250.0 rays/s ETA 00:02");
}

TEST(Progress, SilentWhenNotATerminal) {
  std::FILE* f = std::tmpfile();
  ASSERT_NE(f, nullptr);
  {
    ProgressOptions o;
    o.stream = f;
    ProgressReporter p("scan", 10, o);
    EXPECT_FALSE(p.drawing());
    p.advance(10);
    p.finish();
  }
  EXPECT_EQ(read_all(f), "");
  std::fclose(f);
}

TEST(Progress, QuietWinsOverTerminal) {
  std::FILE* f = std::tmpfile();
  ProgressOptions o;
  o.stream = f;
  o.force_tty = true;
  o.quiet = true;
  ProgressReporter p("scan", 10, o);
  EXPECT_FALSE(p.drawing());
  p.finish();
  EXPECT_EQ(read_all(f), "");
  std::fclose(f);
}

TEST(Progress, DrawsFinalLineOnATerminal) {
  std::FILE* f = std::tmpfile();
  ProgressOptions o;
  o.stream = f;
  o.force_tty = true;
  o.unit = "rays";
  {
    ProgressReporter p("station 1/1", 4, o);
    p.advance(4);
  }
  const std::string out = read_all(f);
  EXPECT_NE(out.find("station 1/1"), std::string::npos);
  EXPECT_NE(out.find("100% 4/4"), std::string::npos);
  EXPECT_EQ(out.back(), '\n');
  std::fclose(f);
}

}  // namespace
}  // namespace tlsbim
