// Log level parsing and filtering; stage timers accumulate per name.
#include <gtest/gtest.h>

#include <chrono>
#include <thread>

#include "core/error.h"
#include "core/log.h"
#include "core/timer.h"

namespace sensvla {

TEST(Log, LevelsParseAndFilter) {
  EXPECT_EQ(parse_log_level("debug"), LogLevel::Debug);
  EXPECT_EQ(parse_log_level("off"), LogLevel::Off);
  EXPECT_THROW(parse_log_level("loud"), Error);
  LogLevel saved = log_level();
  set_log_level(LogLevel::Error);
  int evaluated = 0;
  auto count = [&] { return ++evaluated; };
  SENSVLA_LOG(Info) << "filtered " << count();
  EXPECT_EQ(evaluated, 0) << "a filtered line does not evaluate its arguments";
  testing::internal::CaptureStderr();
  SENSVLA_LOG(Error) << "shown " << count();
  std::string err = testing::internal::GetCapturedStderr();
  EXPECT_EQ(evaluated, 1);
  EXPECT_NE(err.find("Z E shown 1\n"), std::string::npos) << err;
  EXPECT_EQ(err.size(), std::string("2026-01-01T00:00:00.000Z E shown 1\n").size()) << err;
  set_log_level(saved);
}

TEST(StageTimes, AccumulatePerStageInFirstSeenOrder) {
  StageTimes timers;
  for (int i = 0; i < 3; ++i) {
    auto scope = timers.scope("decode");
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  timers.add("encode", 0.5);
  ASSERT_EQ(timers.stages().size(), 2u);
  EXPECT_EQ(timers.stages()[0].first, "decode");
  EXPECT_EQ(timers.stages()[0].second.count, 3);
  EXPECT_GE(timers.seconds("decode"), 0.006);
  EXPECT_DOUBLE_EQ(timers.seconds("encode"), 0.5);
  EXPECT_DOUBLE_EQ(timers.seconds("missing"), 0.0);
}

}  // namespace sensvla
