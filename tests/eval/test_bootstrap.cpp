// The sequence bootstrap (eval/bootstrap.h) on synthetic evaluations whose
// true figures are known: its 95 % intervals of a model's RMSE and of the
// difference between two models cover the truth at about the stated rate
// over many repeated "test splits"; verdicts follow the interval; models
// scored on other sequences are refused.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <random>

#include <nlohmann/json.hpp>

#include "core/error.h"
#include "eval/bootstrap.h"
#include "eval/metrics.h"
#include "eval/seeds.h"
#include "test_util.h"

namespace sensvla::eval {
namespace {

ComponentStats unit_stats() {
  ComponentStats s;
  for (int i = 0; i < kActionDim; ++i) s.names.push_back(kActionNames[i]);
  s.mean = {0, 0, 0, 0, 0, 0};
  s.std = s.min = s.max = s.q01 = s.q99 = {1, 1, 1, 1, 1, 1};
  s.count = 1;
  return s;
}

// One model's metrics.json over `sigma2.size()` sequences: sequence s has
// kRecords samples whose vx errors are N(0, scale^2 sigma2[s]) at every step.
constexpr int kRecords = 10;
nlohmann::json synthetic_eval(const std::vector<double>& sigma2, double scale, std::mt19937_64& rng) {
  std::vector<PredictionRecord> records;
  std::normal_distribution<double> normal(0.0, 1.0);
  for (size_t s = 0; s < sigma2.size(); ++s) {
    const std::string seq = "seq_" + std::to_string(s);
    for (int i = 0; i < kRecords; ++i) {
      PredictionRecord r{seq + "@" + std::to_string(i), seq, s % 2 ? "driving" : "loading", "full", 0, {}, {}};
      for (int k = 0; k < kChunk; ++k) r.predicted[k][0] = scale * std::sqrt(sigma2[s]) * normal(rng);
      records.push_back(r);
    }
  }
  auto j = metrics_to_json(compute_metrics(records, unit_stats()));
  j["action_std"] = {1, 1, 1, 1, 1, 1};
  return j;
}

double vx_of_group(const SequenceBootstrap& boot, size_t model, const std::string& group = "loading") {
  return boot.estimate([&](const MetricView& v) { return v.figure(model, "full", group, "vx"); });
}

Interval vx_of(const SequenceBootstrap& boot, size_t model) {
  return boot.interval([model](const MetricView& v) { return v.figure(model, "full", "aggregate", "vx"); });
}

TEST(Bootstrap, IntervalsCoverTheKnownFiguresAtTheStatedRate) {
  // Sequence difficulty sigma^2 ~ U(0.5, 1.5), so the population vx RMSE is
  // sqrt(E sigma^2) = 1 for model A and 1.2 for model B (independent errors):
  // the true difference is 0.2.
  std::mt19937_64 rng(12345);
  std::uniform_real_distribution<double> difficulty(0.5, 1.5);
  const int repeats = 300;
  int covered_a = 0, covered_diff = 0, holds = 0;
  for (int rep = 0; rep < repeats; ++rep) {
    std::vector<double> sigma2(24);
    for (auto& v : sigma2) v = difficulty(rng);
    const auto a = synthetic_eval(sigma2, 1.0, rng), b = synthetic_eval(sigma2, 1.2, rng);
    const std::vector<ModelMetrics> models = {{"a", "a.json", &a}, {"b", "b.json", &b}};
    BootstrapOptions o;
    o.resamples = 400;
    o.seed = static_cast<uint64_t>(rep);
    const SequenceBootstrap boot(models, o);
    ASSERT_EQ(boot.sequences(), 24u);
    const Interval ia = vx_of(boot, 0);
    covered_a += ia.low <= 1.0 && 1.0 <= ia.high;
    const Interval d = boot.interval([](const MetricView& v) {
      return v.figure(1, "full", "aggregate", "vx") - v.figure(0, "full", "aggregate", "vx");
    });
    covered_diff += d.low <= 0.2 && 0.2 <= d.high;
    holds += verdict_below_zero({-d.estimate, -d.high, -d.low}) == Verdict::Holds;  // "a is below b"
  }
  std::printf("coverage over %d repeats: figure %d, difference %d; difference found in %d\n", repeats, covered_a,
              covered_diff, holds);
  // Nominal 95 %; a percentile bootstrap of 24 sequences covers a little less.
  EXPECT_GE(covered_a, int(0.88 * repeats)) << covered_a << " of " << repeats;
  EXPECT_LE(covered_a, int(0.99 * repeats)) << covered_a << " of " << repeats;
  EXPECT_GE(covered_diff, int(0.88 * repeats)) << covered_diff << " of " << repeats;
  EXPECT_LE(covered_diff, int(0.99 * repeats)) << covered_diff << " of " << repeats;
  // A 20 % difference over 24 sequences is found most of the time, not always.
  EXPECT_GT(holds, repeats / 2);
}

TEST(Bootstrap, VerdictsFollowTheInterval) {
  EXPECT_EQ(verdict_below_zero({-0.3, -0.5, -0.1}), Verdict::Holds);
  EXPECT_EQ(verdict_below_zero({0.3, 0.1, 0.5}), Verdict::DoesNotHold);
  EXPECT_EQ(verdict_below_zero({-0.1, -0.3, 0.1}), Verdict::NotDistinguishable);
  EXPECT_EQ(verdict_name(Verdict::NotDistinguishable), "not distinguishable at 95 %");
  // The same model twice: every difference is exactly 0, never decided.
  std::mt19937_64 rng(1);
  std::vector<double> sigma2(8, 1.0);
  const auto a = synthetic_eval(sigma2, 1.0, rng);
  const std::vector<ModelMetrics> same = {{"a", "a.json", &a}, {"a2", "a2.json", &a}};
  const SequenceBootstrap boot(same);
  const Interval d = boot.interval([](const MetricView& v) {
    return v.figure(1, "full", "loading", "vx") - v.figure(0, "full", "loading", "vx");
  });
  EXPECT_EQ(d.low, 0.0);
  EXPECT_EQ(d.high, 0.0);
  EXPECT_EQ(verdict_below_zero(d), Verdict::NotDistinguishable);
  // Interval tables carry brackets.
  EXPECT_NE(table1_interval_markdown(same, boot).find(" ["), std::string::npos);
  EXPECT_NE(table2_interval_markdown(same, boot).find("| full |"), std::string::npos);
}

TEST(Bootstrap, ModelsOnOtherSequencesOrWithoutSumsAreRefused) {
  std::mt19937_64 rng(2);
  const auto a = synthetic_eval(std::vector<double>(6, 1.0), 1.0, rng);
  const auto b = synthetic_eval(std::vector<double>(5, 1.0), 1.0, rng);
  const std::vector<ModelMetrics> models = {{"a", "a.json", &a}, {"b", "b.json", &b}};
  EXPECT_NE(sensvla::testing::error_of([&] { SequenceBootstrap boot(models); }).find("b.json: ablations.full scores other sequences"),
            std::string::npos);
  nlohmann::json old = a;
  old.erase("action_std");
  EXPECT_FALSE(has_sequence_sums({{"old", "old.json", &old}}));
  EXPECT_TRUE(has_sequence_sums({{"a", "a.json", &a}}));
}

TEST(Bootstrap, OneTestSequenceInAGroupDecidesNoFinding) {
  // Two sequences: one loading, one driving. sensVLA (b) is far better, but
  // a group of one cannot be resampled, so the interval is a point.
  std::mt19937_64 rng(3);
  const auto a = synthetic_eval({1.0, 1.0}, 1.0, rng), b = synthetic_eval({1.0, 1.0}, 0.2, rng);
  const std::vector<ModelMetrics> two = {{"baseline", "a.json", &a}, {"sensVLA", "b.json", &b}};
  const SequenceBootstrap boot(two);
  EXPECT_EQ(boot.smallest_group(), 1u);
  const auto findings = paper_findings(two, boot, 0, 1);
  ASSERT_GE(findings.size(), 1u);
  EXPECT_EQ(findings[0]["verdict"], "not distinguishable at 95 %") << findings[0].dump();
  EXPECT_NE(findings[0]["numbers"].get<std::string>().find("single test sequence"), std::string::npos);
  // With two per group the same difference is decided.
  std::mt19937_64 rng2(3);
  const auto c = synthetic_eval({1.0, 1.0, 1.0, 1.0}, 1.0, rng2), d = synthetic_eval({1.0, 1.0, 1.0, 1.0}, 0.2, rng2);
  const std::vector<ModelMetrics> four = {{"baseline", "c.json", &c}, {"sensVLA", "d.json", &d}};
  const SequenceBootstrap boot4(four);
  EXPECT_EQ(boot4.smallest_group(), 2u);
  EXPECT_EQ(paper_findings(four, boot4, 0, 1)[0]["verdict"], "holds");
}

// Training seeds (eval/seeds.h) and the findings on the seeds' mean.

TEST(Seeds, StudentQuantilesAreTheTabulatedOnes) {
  EXPECT_DOUBLE_EQ(student_t_quantile(0.95, 1), 12.706);
  EXPECT_DOUBLE_EQ(student_t_quantile(0.95, 2), 4.303);
  EXPECT_DOUBLE_EQ(student_t_quantile(0.99, 4), 4.604);
  EXPECT_DOUBLE_EQ(student_t_quantile(0.95, 200), 1.960);
  EXPECT_THROW(student_t_quantile(0.95, 0), sensvla::Error);
  EXPECT_THROW(student_t_quantile(0.8, 3), sensvla::Error);
  EXPECT_THROW(across_seeds({}), sensvla::Error);
  const SeedInterval one = across_seeds({1.5});
  EXPECT_FALSE(std::isfinite(one.half_width));
  EXPECT_EQ(format_seed_interval(one, 2), "1.50");
  const SeedInterval three = across_seeds({1.0, 2.0, 3.0});
  EXPECT_DOUBLE_EQ(three.mean, 2.0);
  EXPECT_DOUBLE_EQ(three.sd, 1.0);
  EXPECT_NEAR(three.half_width, 4.303 / std::sqrt(3.0), 1e-12);
  EXPECT_EQ(format_seed_interval(three, 2), "2.00 ± 2.48");
}

TEST(Seeds, ThreeSeedIntervalsCoverTheTrueMeanAtTheStatedRate) {
  // Three "seeds" drawn from N(2, 0.5^2): the t interval must cover 2 in ~95 % of repeats.
  std::mt19937_64 rng(77);
  std::normal_distribution<double> seed_effect(2.0, 0.5);
  const int repeats = 4000;
  int covered = 0;
  for (int r = 0; r < repeats; ++r) {
    const SeedInterval i = across_seeds({seed_effect(rng), seed_effect(rng), seed_effect(rng)});
    covered += i.low() <= 2.0 && 2.0 <= i.high();
  }
  const double rate = double(covered) / repeats;
  std::printf("t interval coverage over %d repeats of 3 seeds: %.3f\n", repeats, rate);
  EXPECT_GT(rate, 0.935);
  EXPECT_LT(rate, 0.965);
}

TEST(Seeds, FindingsOnTheSeedMeanAndTheSpreadAcrossSeeds) {
  // Three seeds per model on the same 8 test sequences: sensVLA's errors are 0.8x the baseline's.
  std::mt19937_64 rng(5);
  const std::vector<double> difficulty = {0.6, 1.4, 0.9, 1.1, 1.2, 0.8, 1.0, 1.3};
  std::vector<nlohmann::json> base, ours;
  for (int k = 0; k < 3; ++k) base.push_back(synthetic_eval(difficulty, 1.0 + 0.02 * k, rng));
  for (int k = 0; k < 3; ++k) ours.push_back(synthetic_eval(difficulty, 0.8 + 0.02 * k, rng));
  std::vector<ModelMetrics> all, b, o;
  for (int k = 0; k < 3; ++k) all.push_back({"baseline", "b" + std::to_string(k), &base[k]}), b.push_back(all.back());
  for (int k = 0; k < 3; ++k) all.push_back({"sensVLA", "o" + std::to_string(k), &ours[k]}), o.push_back(all.back());
  const SequenceBootstrap boot(all);

  // One seed per side is the two-model call, exactly.
  EXPECT_EQ(paper_findings(all, boot, std::vector<size_t>{0}, std::vector<size_t>{3}).dump(),
            paper_findings(all, boot, 0, 3).dump());
  // The pooled difference is the mean of the per-seed differences; it holds here.
  const auto pooled = paper_findings(all, boot, {0, 1, 2}, {3, 4, 5});
  double mean_difference = 0;
  std::vector<double> per_seed;
  for (size_t k = 0; k < 3; ++k) {
    const double d = vx_of_group(boot, 3 + k) - vx_of_group(boot, k);
    per_seed.push_back(d);
    mean_difference += d / 3;
  }
  EXPECT_NEAR(pooled[0]["difference"]["estimate"].get<double>(), mean_difference, 1e-12);
  EXPECT_EQ(pooled[0]["verdict"], "holds") << pooled[0].dump();
  EXPECT_NE(pooled[0]["numbers"].get<std::string>().find("mean of 3 training seeds"), std::string::npos);
  EXPECT_THROW(paper_findings(all, boot, {0, 1}, {3}), sensvla::Error);

  const auto summary = seed_summary(b, o, {0, 1, 2});
  ASSERT_EQ(summary["findings"].size(), 1u);  // no no-cam / no-bev ablations in these evaluations
  const auto& diff = summary["findings"][0]["difference"];
  for (size_t k = 0; k < 3; ++k) EXPECT_NEAR(diff["values"][k].get<double>(), per_seed[k], 1e-12);
  const SeedInterval expect = across_seeds(per_seed);
  EXPECT_NEAR(diff["high"].get<double>(), expect.high(), 1e-12);
  EXPECT_EQ(summary["findings"][0]["verdict"], verdict_name(verdict_below_zero({expect.mean, expect.low(), expect.high()})));
  bool agg_row = false;
  for (const auto& row : summary["rows"]) {
    if (row["quantity"] != "Agg full") continue;
    agg_row = true;
    EXPECT_EQ(row["baseline"]["values"].size(), 3u);
    EXPECT_LT(row["sensvla"]["mean"].get<double>(), row["baseline"]["mean"].get<double>());
  }
  EXPECT_TRUE(agg_row);
  const std::string md = seed_summary_markdown(summary);
  EXPECT_NE(md.find("| Agg full |"), std::string::npos) << md;
  EXPECT_NE(md.find("sensVLA's v_x RMSE on the loading group is below the baseline's"), std::string::npos);
  EXPECT_THROW(seed_summary(b, o, {0, 1}), sensvla::Error);
}

}  // namespace
}  // namespace sensvla::eval
