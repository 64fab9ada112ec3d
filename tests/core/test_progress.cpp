// Progress bar text: counts, rate, ETA; plain lines when not a terminal.
#include <gtest/gtest.h>

#include <cstdio>
#include <string>

#include "core/progress.h"

namespace sensvla {

TEST(Progress, RenderShowsCountRateAndEta) {
  ProgressOptions options;
  options.quiet = true;
  options.terminal = 1;
  Progress bar("train", 200, options);
  bar.set(50);
  bar.set_postfix("loss 0.5");
  std::string text = bar.render();
  EXPECT_NE(text.find("train ["), std::string::npos) << text;
  EXPECT_NE(text.find(" 25% 50/200 it"), std::string::npos) << text;
  EXPECT_NE(text.find("it/s"), std::string::npos) << text;
  EXPECT_NE(text.find("ETA "), std::string::npos) << text;
  EXPECT_NE(text.find("| loss 0.5"), std::string::npos) << text;
}

TEST(Progress, PlainModeWritesWholeLines) {
  std::FILE* sink = std::tmpfile();
  {
    ProgressOptions options;
    options.terminal = 0;
    options.out = sink;
    options.plain_interval_s = 1e9;  // only the first and the final line
    Progress bar("index", 3, options);
    bar.advance();
    bar.advance();
    bar.advance();
  }
  std::rewind(sink);
  char buf[4096];
  size_t n = std::fread(buf, 1, sizeof buf, sink);
  std::fclose(sink);
  std::string text(buf, n);
  EXPECT_EQ(text.find('\r'), std::string::npos) << "no carriage returns outside a terminal";
  EXPECT_EQ(std::count(text.begin(), text.end(), '\n'), 2) << text;
  EXPECT_NE(text.find("100% 3/3"), std::string::npos) << text;
}

TEST(Progress, Formatting) {
  EXPECT_EQ(format_duration(12.34), "12.3s");
  EXPECT_EQ(format_duration(187), "3m07s");
  EXPECT_EQ(format_duration(3720), "1h02m");
  EXPECT_EQ(format_si(1234), "1.23 k");
  EXPECT_EQ(format_si(45600000), "45.6 M");
  EXPECT_EQ(format_si(7), "7.0");
}

}  // namespace sensvla
