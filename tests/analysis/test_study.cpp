// The study's estimators (core/analysis/study.h) on synthetic jobs whose points are drawn
// from the model with known c, mu, c0 and a per group and Gaussian noise: the pooled and
// shared-mu fits recover them, the fit and bootstrap errors cover the truth at about their
// nominal one-sigma rate over many seeds, and the edge cases give a message, not a number.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "core/analysis/study.h"

namespace pileflow::analysis {
namespace {

struct Truth {
  double c, c0, a;
};
constexpr double kMu = 0.38, kVvib = 50.0;

// v = c v_vib s / (mu^2 - s^2) (docs/physics.md §8), noise sd 0.5 mm/s on v_bar and v_t0,
// 0.02 on h_s/h; slopes uniform in [0.03, 0.3].
JobPoints synthetic_job(const Truth& t, std::mt19937_64& rng, std::size_t points, double v_vib = kVvib) {
  std::uniform_real_distribution<double> slope(0.03, 0.3);
  std::normal_distribution<double> noise(0.0, 1.0);
  JobPoints job;
  job.v_vib_mm_s = v_vib;
  job.repose_slope = kMu;
  for (std::size_t k = 0; k < points; ++k) {
    const double s = slope(rng);
    const double law = v_vib * s / (kMu * kMu - s * s);
    TransportPoint bulk;
    bulk.slope = s, bulk.h_mm = 5.0, bulk.velocity_mm_s = t.c * law + 0.5 * noise(rng);
    job.bulk.push_back(bulk);
    TransportPoint surface = bulk;
    surface.velocity_mm_s = t.c0 * law + 0.5 * noise(rng);
    surface.velocity_err_mm_s = 0.5;
    job.surface.push_back(surface);
    job.layer.push_back({s, 5.0, 5.0 * (t.a * s + 0.02 * noise(rng))});
  }
  return job;
}

std::vector<StudyGroup> synthetic_study(const std::vector<Truth>& truths, std::size_t jobs, std::size_t points,
                                        std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::vector<StudyGroup> groups;
  for (std::size_t g = 0; g < truths.size(); ++g) {
    StudyGroup group;
    group.key = "group=" + std::to_string(g);
    for (std::size_t j = 0; j < jobs; ++j) group.jobs.push_back(synthetic_job(truths[g], rng, points));
    groups.push_back(group);
  }
  return groups;
}

const std::vector<Truth> kTruths = {{0.05, 0.12, 2.0}, {0.07, 0.15, 2.5}, {0.09, 0.2, 3.0}};

TEST(Study, PooledFitRecoversTheSharedMuAndEachGroupsParameters) {
  StudyOptions options;
  options.bootstrap_samples = 0;
  const StudyTable table = study_table(synthetic_study(kTruths, 6, 60, 7), options);
  ASSERT_EQ(table.rows.size(), 3U);
  ASSERT_TRUE(std::isfinite(table.mu.value)) << table.note;
  EXPECT_NEAR(table.mu.value, kMu, 4.0 * table.mu.err);
  EXPECT_LT(table.mu.err, 0.02);
  for (std::size_t g = 0; g < 3; ++g) {
    const StudyRow& row = table.rows[g];
    SCOPED_TRACE(row.key + " " + row.note);
    EXPECT_EQ(row.n_jobs, 6U);
    EXPECT_EQ(row.n_points, 360U);
    EXPECT_NEAR(row.c.value, kTruths[g].c, 4.0 * row.c.err);
    EXPECT_NEAR(row.c0.value, kTruths[g].c0, 4.0 * row.c0.err + 0.01 * kTruths[g].c0);  // mu's error not in c0's
    EXPECT_NEAR(row.a.value, kTruths[g].a, 4.0 * row.a.err);
    const double v_ref_true = kTruths[g].c * kVvib * 0.2 / (kMu * kMu - 0.04);
    EXPECT_NEAR(row.v_bar_ref.value, v_ref_true, 4.0 * row.v_bar_ref.err);
    EXPECT_NEAR(row.mu_free.value, kMu, 4.0 * row.mu_free.err);  // each group's own mu agrees
    // c and mu are strongly correlated along the valley of a free fit.
    EXPECT_GT(row.c_mu_correlation, 0.8);
  }
}

// Over many seeds, |estimate - truth| < err about 68.3 % of the time. Binomial 2-sigma band
// for 300 draws: +-5.4 %; the errors are first-order (delta method, Jacobian), so the band
// is widened to 60-77 %.
TEST(Study, FitErrorsCoverTheTruthAtTheirNominalRate) {
  StudyOptions options;
  options.bootstrap_samples = 0;
  std::size_t mu_in = 0, c_in = 0, v_in = 0, c_total = 0;
  const int seeds = 300;
  for (int seed = 0; seed < seeds; ++seed) {
    const StudyTable t = study_table(synthetic_study(kTruths, 3, 20, 1000 + static_cast<std::uint64_t>(seed)), options);
    ASSERT_TRUE(std::isfinite(t.mu.value)) << t.note;
    mu_in += std::fabs(t.mu.value - kMu) < t.mu.err;
    for (std::size_t g = 0; g < 3; ++g) {
      c_in += std::fabs(t.rows[g].c.value - kTruths[g].c) < t.rows[g].c.err;
      const double v_ref_true = kTruths[g].c * kVvib * 0.2 / (kMu * kMu - 0.04);
      v_in += std::fabs(t.rows[g].v_bar_ref.value - v_ref_true) < t.rows[g].v_bar_ref.err;
      ++c_total;
    }
  }
  const double mu_rate = static_cast<double>(mu_in) / seeds;
  const double c_rate = static_cast<double>(c_in) / static_cast<double>(c_total);
  const double v_rate = static_cast<double>(v_in) / static_cast<double>(c_total);
  EXPECT_GT(mu_rate, 0.60);
  EXPECT_LT(mu_rate, 0.77);
  EXPECT_GT(c_rate, 0.60);
  EXPECT_LT(c_rate, 0.77);
  EXPECT_GT(v_rate, 0.60);
  EXPECT_LT(v_rate, 0.77);
  RecordProperty("mu_coverage", std::to_string(mu_rate));
  RecordProperty("c_coverage", std::to_string(c_rate));
}

// The bootstrap over 8 replicate jobs per group: its sd underestimates the sampling sd by
// about sqrt(7/8) (resampling n items), so nominal coverage is about 65 %; 80 draws give a
// binomial 2-sigma band of +-10.6 %: 52-78 %.
TEST(Study, BootstrapOverJobsCoversTheTruth) {
  StudyOptions options;
  options.bootstrap_samples = 60;
  std::size_t c_in = 0, mu_in = 0, total = 0;
  const int seeds = 80;
  for (int seed = 0; seed < seeds; ++seed) {
    options.seed = static_cast<std::uint64_t>(seed) + 5;
    const StudyTable t = study_table(synthetic_study(kTruths, 8, 12, 5000 + static_cast<std::uint64_t>(seed)), options);
    ASSERT_TRUE(std::isfinite(t.mu.err_bootstrap)) << t.note;
    mu_in += std::fabs(t.mu.value - kMu) < t.mu.err_bootstrap;
    for (std::size_t g = 0; g < 3; ++g) {
      ASSERT_TRUE(std::isfinite(t.rows[g].c.err_bootstrap)) << t.rows[g].note;
      c_in += std::fabs(t.rows[g].c.value - kTruths[g].c) < t.rows[g].c.err_bootstrap;
      ++total;
    }
  }
  const double c_rate = static_cast<double>(c_in) / static_cast<double>(total);
  const double mu_rate = static_cast<double>(mu_in) / seeds;
  EXPECT_GT(c_rate, 0.52);
  EXPECT_LT(c_rate, 0.78);
  EXPECT_GT(mu_rate, 0.52);
  EXPECT_LT(mu_rate, 0.78);
}

TEST(Study, JobsOfDifferentAmplitudesShareAGroupThroughTheirVvib) {
  // The law is proportional to v_vib: a group of jobs at 30 and 60 mm/s has one c.
  std::mt19937_64 rng(3);
  StudyGroup group{"mixed", {}};
  for (int j = 0; j < 4; ++j) group.jobs.push_back(synthetic_job(kTruths[1], rng, 60, j % 2 ? 30.0 : 60.0));
  StudyOptions options;
  options.bootstrap_samples = 0;
  options.mu_mode = MuMode::fixed;
  options.mu_value = kMu;
  const StudyTable t = study_table({group}, options);
  EXPECT_NEAR(t.rows[0].c.value, kTruths[1].c, 4.0 * t.rows[0].c.err);
  EXPECT_NEAR(t.rows[0].v_vib_mm_s, 45.0, 1e-12);
}

TEST(Study, EdgeCasesGiveAMessageNotANumber) {
  StudyOptions options;
  options.bootstrap_samples = 20;
  const StudyTable empty = study_table({}, options);
  EXPECT_TRUE(empty.rows.empty());
  EXPECT_NE(empty.note.find("no jobs selected"), std::string::npos) << empty.note;

  // One job: the fit gives a value with its error, the bootstrap over jobs says why not.
  StudyTable one = study_table(synthetic_study({kTruths[0]}, 1, 60, 9), options);
  ASSERT_EQ(one.rows.size(), 1U);
  EXPECT_TRUE(std::isfinite(one.rows[0].c.value));
  EXPECT_TRUE(std::isnan(one.rows[0].c.err_bootstrap));
  EXPECT_NE(one.rows[0].note.find("one job: no bootstrap over jobs"), std::string::npos) << one.rows[0].note;

  // mu fixed below every slope: no c, and the note says so.
  options.mu_mode = MuMode::fixed;
  options.mu_value = 0.02;
  const StudyTable steep = study_table(synthetic_study({kTruths[0]}, 2, 30, 11), options);
  EXPECT_TRUE(std::isnan(steep.rows[0].c.value));
  EXPECT_TRUE(std::isnan(steep.rows[0].v_bar_ref.value));
  EXPECT_NE(steep.rows[0].note.find("every point has s >= mu"), std::string::npos) << steep.rows[0].note;

  // Points on a straight line (no curvature): the shared mu is not bounded, said as such.
  options.mu_mode = MuMode::pooled;
  std::vector<StudyGroup> linear = synthetic_study(kTruths, 2, 30, 13);
  for (auto& g : linear) {
    for (auto& job : g.jobs) {
      for (auto& p : job.bulk) p.velocity_mm_s = 10.0 * p.slope;
    }
  }
  const StudyTable unbounded = study_table(linear, options);
  EXPECT_TRUE(std::isnan(unbounded.rows[0].c.value));
  EXPECT_NE(unbounded.note.find("shared-mu fit failed"), std::string::npos) << unbounded.note;
}

}  // namespace
}  // namespace pileflow::analysis
