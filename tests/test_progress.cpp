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

// A log line written while a bar is drawn gets a line of its own: the bar is cleared before it
// and drawn again after it (issue 15: "ETA 00:00[info] station 3/5 ..." before).
TEST(Progress, LogLinesAreWrittenAboveTheStatusLine) {
  std::FILE* f = std::tmpfile();
  ASSERT_NE(f, nullptr);
  TerminalStatus status;
  status.show(f, "station 1/2 [##..] 50%");
  status.above([&] { std::fputs("[info] station 1/2: 100 points\n", f); });
  status.show(f, "station 2/2 [#...] 25%");
  status.finish(f, "station 2/2 [####] 100%");
  status.above([&] { std::fputs("[info] done\n", f); });  // no bar any more: nothing to clear or redraw
  const std::string clear = "\r\033[2K";
  EXPECT_EQ(read_all(f), clear + "station 1/2 [##..] 50%" + clear + "[info] station 1/2: 100 points\nstation 1/2 [##..] 50%" + clear +
                             "station 2/2 [#...] 25%" + clear + "station 2/2 [####] 100%\n[info] done\n");
  std::fclose(f);
}

TEST(Progress, CountsAnAbsoluteAmountAgainstATotalSetLater) {
  std::FILE* f = std::tmpfile();
  ProgressOptions o;
  o.stream = f;
  o.force_tty = true;
  o.unit = "points";
  {
    ProgressReporter p("station 1/1", 0, o);
    p.set_total(2000);
    p.set_done(500);
    p.set_done(400);  // a count never goes back
    EXPECT_EQ(p.done(), 500u);
    p.set_total(1800);  // the scan held fewer points than rays
    p.set_done(1800);
  }
  const std::string out = read_all(f);
  EXPECT_NE(out.find("100% 1800/1800"), std::string::npos) << out;
  EXPECT_NE(out.find("points/s"), std::string::npos) << out;
  std::fclose(f);
}

}  // namespace
}  // namespace tlsbim
