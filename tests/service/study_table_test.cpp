// `pileflow table --mu ...`, `plot --table --mu` and `pileflow report` against a real
// pileflowd, SQLite store and ZeroMQ. The store is filled through the Store API with
// finished jobs whose measurements are drawn from the NDT law (docs/physics.md §8) with
// known c, mu, c_0 and a per condition, with noise, dropouts and thin rows; v_t0 and h_s
// come from the core's exponential fit of synthetic velocity profiles and each job's own
// fits from the core's per-job fits, as a real run stores them. The estimators' coverage
// over many seeds is tested in tests/analysis/test_study.cpp; here, the wiring.
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <numbers>
#include <random>
#include <regex>
#include <sstream>

#include <gtest/gtest.h>

#include "core/analysis/fits.h"
#include "core/analysis/simulation.h"
#include "core/analysis/writers.h"
#include "core/job/spec.h"
#include "server/store.h"
#include "tests/service/harness.h"

namespace pileflow::testing {
namespace {

constexpr double kMu = 0.40;      // the shared mu of every condition
constexpr double kGrainD = 0.5;   // mm, the presets' grain diameter
constexpr double kMinH = 2 * kGrainD;  // the per-job fits refuse thinner rows
constexpr double kFrequency = 200.0;

struct Condition {
  double amplitude_mm, c, c0, a;
  int jobs;
};
// Three replicated conditions and one of a single job.
const std::vector<Condition> kConditions = {
    {0.02, 0.05, 0.12, 2.0, 4}, {0.04, 0.07, 0.15, 2.5, 4}, {0.06, 0.09, 0.20, 3.0, 4}, {0.08, 0.06, 0.14, 2.2, 1}};

double v_vib(double amplitude_mm) { return amplitude_mm * 2.0 * std::numbers::pi * kFrequency; }
double law(double s) { return s / (kMu * kMu - s * s); }  // v / (c v_vib), physics §8

struct SyntheticJob {
  job::Output output;
  std::size_t admitted = 0;  // v_bar rows the per-job admission keeps (finite, h and window >= 2 d)
};

// 40 rows at 3 radii: slopes uniform in [0.03, 0.30], h = 6 mm; 15 % thin rows (h = 0.6 mm)
// and of the rest 10 % whose slope window reaches thin pile, both with v_bar five times the
// law (refused, or the fits would be far off), and 5 % dropouts (no v_bar). v_bar has noise sd 5 % of the law at s = 0.15; each thick row has a velocity
// profile v(z) = v_t0 exp(-z / h_s) with 3 % noise per bin, v_t0 = c0 v_vib s/(mu² - s²),
// h_s = a s h, fitted by the core (fit_exponential).
SyntheticJob synthetic_job(const Condition& condition, std::mt19937_64& rng, double repose) {
  std::uniform_real_distribution<double> slope(0.03, 0.30), unit(0.0, 1.0);
  std::normal_distribution<double> noise(0.0, 1.0);
  const double vv = v_vib(condition.amplitude_mm);
  SyntheticJob out;
  analysis::AnalysisResult analysis;
  const double radii[] = {2.5, 5.0, 7.5};
  for (int k = 0; k < 40; ++k) {
    analysis::MeasurementRow row;
    row.t_s = 0.1 * (1 + k / 3);
    row.r_mm = radii[k % 3];
    row.slope = slope(rng);
    const bool thin = unit(rng) < 0.15, thin_window = !thin && unit(rng) < 0.1, dropout = unit(rng) < 0.05;
    row.h_mm = thin ? 0.6 : 6.0;
    row.slope_window_lowest_h_mm = thin || thin_window ? 0.6 : row.h_mm;
    const double v_bar = condition.c * vv * law(row.slope);
    row.v_bar_mm_s = dropout ? NAN
                     : thin || thin_window ? 5.0 * v_bar
                                           : v_bar + 0.05 * condition.c * vv * law(0.15) * noise(rng);
    row.q_mm2_s = row.v_bar_mm_s * row.h_mm;
    if (!thin && !thin_window && !dropout) ++out.admitted;
    if (!thin) {
      analysis::VelocityProfile profile;
      profile.t_a_s = row.t_s, profile.t_b_s = row.t_s + 0.05, profile.r_mm = row.r_mm, profile.h_mm = row.h_mm;
      const double v_t0 = condition.c0 * vv * law(row.slope), h_s = condition.a * row.slope * row.h_mm;
      for (int b = 0; b < 6; ++b) {
        const double z = (b + 0.5) * kGrainD;
        const double v = v_t0 * std::exp(-z / h_s);
        profile.bins.push_back({z, v * (1.0 + 0.03 * noise(rng)), 0.03 * v, 20});
      }
      const analysis::SurfaceFlow flow = analysis::fit_exponential(profile, kGrainD);
      row.v_t0_mm_s = flow.v_t0_mm_s, row.v_t0_err_mm_s = flow.v_t0_err_mm_s;
      row.h_s_mm = flow.h_s_mm, row.h_s_err_mm = flow.h_s_err_mm;
      analysis.velocity_profiles.push_back(profile);
    }
    analysis.measurements.push_back(row);
  }
  analysis::FitOptions fit;
  fit.v_vib_mm_s = vv;
  fit.repose_slope = repose;
  fit.min_h_mm = kMinH;
  analysis.fits = analysis::fit_measurements(analysis.measurements, fit);
  out.output.result.set_state_hash("00000000cafebabe");
  out.output.result.set_repose_slope(repose);
  analysis::fill_fits(analysis, out.output.result);
  out.output.files["measurements.csv"] = analysis::measurements_csv(analysis.measurements);
  out.output.files["velocity_profiles.csv"] = analysis::velocity_profiles_csv(analysis.velocity_profiles);
  return out;
}

struct Filled {
  std::vector<std::size_t> admitted;  // per condition
  std::vector<double> repose;         // per condition: the mean of its jobs' repose slopes
};

// Jobs of kConditions (small-2d, amplitude as given) and one small-3d job.
Filled fill_store(const TempDir& dir) {
  server::Store store(dir / "pileflow.sqlite");
  std::mt19937_64 rng(20261216);
  std::normal_distribution<double> repose_noise(0.0, 0.01);
  Filled filled;
  std::uint64_t seed = 1;
  auto add = [&](const std::string& preset, const Condition& condition, double repose) {
    auto spec = job::preset(preset);
    spec.set_seed(seed++);
    spec.set_amplitude_mm(condition.amplitude_mm);
    spec.set_frequency_hz(kFrequency);
    auto job = synthetic_job(condition, rng, repose);
    const auto id = store.submit({spec}, "tester", false)[0].id;
    store.start(id);
    store.finish_succeeded(id, job.output);
    return job.admitted;
  };
  for (const auto& condition : kConditions) {
    std::size_t admitted = 0;
    double repose_sum = 0;
    for (int j = 0; j < condition.jobs; ++j) {
      const double repose = kMu + repose_noise(rng);
      repose_sum += repose;
      admitted += add("small-2d", condition, repose);
    }
    filled.admitted.push_back(admitted);
    filled.repose.push_back(repose_sum / condition.jobs);
  }
  add("small-3d", kConditions[1], kMu);
  return filled;
}

double number(const nlohmann::json& j) { return j.is_number() ? j.get<double>() : NAN; }

class StudyTable : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new TempDir;
    filled_ = new Filled(fill_store(*dir_));
    daemon_ = new Daemon(*dir_);
  }
  static void TearDownTestSuite() {
    EXPECT_EQ(daemon_->terminate(), 0);
    delete daemon_;
    delete filled_;
    delete dir_;
  }
  static TempDir* dir_;
  static Filled* filled_;
  static Daemon* daemon_;
};
TempDir* StudyTable::dir_ = nullptr;
Filled* StudyTable::filled_ = nullptr;
Daemon* StudyTable::daemon_ = nullptr;

TEST_F(StudyTable, PooledRecoversTheSharedMuAndEachConditionsParametersWithBothErrors) {
  const auto result = daemon_->client({"table", "--by", "amplitude_mm", "--mu", "pooled", "--preset", "small-2d", "--json"});
  ASSERT_EQ(result.exit_code, 0) << result.err;
  EXPECT_EQ(result.out.find("NaN"), std::string::npos);
  const auto table = result.json();
  EXPECT_EQ(table["mu_mode"], "pooled");
  // The shared mu: within 4 of its standard errors of the truth (one seed), and precise.
  ASSERT_TRUE(table["mu"].is_number()) << table.dump(2);
  EXPECT_NEAR(number(table["mu"]), kMu, 4 * number(table["mu_err"]));
  EXPECT_LT(number(table["mu_err"]), 0.02);
  EXPECT_TRUE(table["mu_err_bootstrap"].is_number());
  ASSERT_EQ(table["rows"].size(), kConditions.size());
  for (std::size_t g = 0; g < kConditions.size(); ++g) {
    const auto& row = table["rows"][g];
    const Condition& truth = kConditions[g];
    SCOPED_TRACE(row.dump());
    EXPECT_EQ(row["key"], nlohmann::json({{"amplitude_mm", job::format_number(truth.amplitude_mm)}}));
    EXPECT_EQ(row["n_jobs"], truth.jobs);
    EXPECT_EQ(row["n_points"], filled_->admitted[g]);  // thin rows and dropouts refused
    for (const char* name : {"c", "c0", "a", "v_bar_ref", "mu_free"}) {
      for (const std::string suffix : {"", "_err", "_err_bootstrap"}) {
        EXPECT_TRUE(row.contains(name + suffix)) << name << suffix;
      }
      EXPECT_TRUE(row[name].is_number()) << name;
      EXPECT_TRUE(row[std::string(name) + "_err"].is_number()) << name;
    }
    EXPECT_EQ(row["reference_slope"], 0.2);
    EXPECT_NEAR(number(row["c"]), truth.c, 4 * number(row["c_err"]));
    EXPECT_NEAR(number(row["a"]), truth.a, 4 * number(row["a_err"]));
    // c0's fit error leaves out mu's; 2 % of c0 for that (as tests/analysis/test_study.cpp).
    EXPECT_NEAR(number(row["c0"]), truth.c0, 4 * number(row["c0_err"]) + 0.02 * truth.c0);
    const double v_ref = truth.c * v_vib(truth.amplitude_mm) * 0.2 / (kMu * kMu - 0.04);
    EXPECT_NEAR(number(row["v_bar_ref"]), v_ref, 4 * number(row["v_bar_ref_err"]));
    EXPECT_NEAR(number(row["mu_free"]), kMu, 4 * number(row["mu_free_err"]));
    EXPECT_GT(number(row["c_mu_correlation"]), 0.8);  // the free fit's valley
    // The mean ± sd of the jobs' own fits beside the pooled values.
    EXPECT_EQ(row["per_job"]["ndt_bulk.c"]["n"], truth.jobs);
    if (truth.jobs > 1) {
      // Replicates drawn alike: the bootstrap over jobs and the fit error agree to within
      // the scatter of a 4-job bootstrap.
      for (const char* name : {"c", "a"}) {
        const double ratio = number(row[std::string(name) + "_err_bootstrap"]) / number(row[std::string(name) + "_err"]);
        EXPECT_GT(ratio, 0.25) << name;
        EXPECT_LT(ratio, 4.0) << name;
      }
      EXPECT_EQ(row["note"], "");
    } else {
      EXPECT_TRUE(row["c_err_bootstrap"].is_null());
      EXPECT_NE(row["note"].get<std::string>().find("one job: no bootstrap over jobs"), std::string::npos);
    }
  }
  const auto text = daemon_->client({"table", "--by", "amplitude_mm", "--mu", "pooled", "--preset", "small-2d"});
  ASSERT_EQ(text.exit_code, 0) << text.err;
  EXPECT_NE(text.out.find("mu = "), std::string::npos) << text.out;
  EXPECT_NE(text.out.find("amplitude_mm=0.08: one job: no bootstrap over jobs"), std::string::npos) << text.out;
  EXPECT_EQ(text.out.find("nan"), std::string::npos) << text.out;
}

TEST_F(StudyTable, ReposeAndFixedMuUseThatMu) {
  const auto repose = daemon_->client_json({"table", "--by", "amplitude_mm", "--mu", "repose", "--dimension", "2"});
  EXPECT_EQ(repose["mu_mode"], "repose");
  EXPECT_TRUE(repose["mu"].is_null());
  ASSERT_EQ(repose["rows"].size(), kConditions.size());
  for (std::size_t g = 0; g < kConditions.size(); ++g) {
    EXPECT_NEAR(number(repose["rows"][g]["mu"]), filled_->repose[g], 1e-12);
  }
  const auto fixed = daemon_->client_json({"table", "--by", "amplitude_mm", "--mu", "0.4", "--preset", "small-2d",
                                           "--reference-slope", "0.1"});
  EXPECT_EQ(fixed["mu_mode"], "fixed");
  EXPECT_EQ(fixed["mu"], 0.4);
  EXPECT_TRUE(fixed["mu_err"].is_null());
  for (std::size_t g = 0; g < kConditions.size(); ++g) {
    const auto& row = fixed["rows"][g];
    EXPECT_EQ(row["reference_slope"], 0.1);
    EXPECT_NEAR(number(row["c"]), kConditions[g].c, 4 * number(row["c_err"])) << row.dump();
    const double v_ref = kConditions[g].c * v_vib(kConditions[g].amplitude_mm) * 0.1 / (kMu * kMu - 0.01);
    EXPECT_NEAR(number(row["v_bar_ref"]), v_ref, 4 * number(row["v_bar_ref_err"])) << row.dump();
  }
}

TEST_F(StudyTable, RefusalsGiveMessagesNotNumbers) {
  // Every point at s >= mu: no admissible point, a note instead of c.
  const auto steep = daemon_->client({"table", "--by", "amplitude_mm", "--mu", "0.02", "--preset", "small-2d", "--json"});
  ASSERT_EQ(steep.exit_code, 0) << steep.err;
  const auto steep_table = steep.json();  // held: a range over a temporary's member would dangle
  for (const auto& row : steep_table["rows"]) {
    EXPECT_TRUE(row["c"].is_null());
    EXPECT_NE(row["note"].get<std::string>().find("no admissible point, every point has s >= mu = 0.02"),
              std::string::npos)
        << row["note"];
  }
  for (const std::string bad : {"2.5", "0", "-0.1", "abc", "nan"}) {
    const auto refused = daemon_->client({"table", "--by", "amplitude_mm", "--mu", bad});
    EXPECT_EQ(refused.exit_code, 2) << bad;
    EXPECT_NE(refused.err.find("--mu " + bad + ": allowed pooled, repose or a number in (0, 2)"), std::string::npos)
        << refused.err;
  }
  const auto slope = daemon_->client({"table", "--mu", "pooled", "--preset", "small-2d", "--reference-slope", "3"});
  EXPECT_EQ(slope.exit_code, 2);
  EXPECT_NE(slope.err.find("--reference-slope 3: allowed a number in (0, 2)"), std::string::npos) << slope.err;
  // An empty selection.
  const auto empty = daemon_->client({"table", "--by", "amplitude_mm", "--mu", "pooled", "--preset", "paper-2d"});
  EXPECT_NE(empty.exit_code, 0);
  EXPECT_NE(empty.err.find("no succeeded jobs of preset paper-2d in the selection: nothing to fit"), std::string::npos)
      << empty.err;
  // One mu over 2D and 3D jobs.
  const auto mixed = daemon_->client({"table", "--by", "amplitude_mm", "--mu", "pooled"});
  EXPECT_EQ(mixed.exit_code, 2);
  EXPECT_NE(mixed.err.find("the selection holds 13 2D and 1 3D jobs"), std::string::npos) << mixed.err;
  // The plain table is unchanged by the new fields: mean ± sd of the per-job fits.
  const auto plain = daemon_->client_json({"table", "--by", "amplitude_mm", "--preset", "small-2d"});
  ASSERT_EQ(plain["rows"].size(), kConditions.size());
  EXPECT_EQ(plain["rows"][0]["count"], 4);
  EXPECT_TRUE(plain["rows"][0]["values"].contains("ndt_bulk.c"));
}

bool is_png(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  char magic[8] = {};
  in.read(magic, 8);
  return in && std::string(magic, 8) == "\x89PNG\r\n\x1a\n" && std::filesystem::file_size(path) > 1000;
}

TEST_F(StudyTable, PlotTableDrawsTheStudyValueWithBothErrors) {
  const auto out = *dir_ / "plot";
  const auto plot = daemon_->client_json({"plot", "--table", "c", "--by", "amplitude_mm", "--mu", "pooled",
                                          "--preset", "small-2d", "--out", out.string()});
  ASSERT_EQ(plot["png"].size(), 1u);
  EXPECT_TRUE(is_png(plot["png"][0].get<std::string>())) << plot.dump();
  std::ifstream script(out / "table_c_by_amplitude_mm.gp");
  std::stringstream text;
  text << script.rdbuf();
  EXPECT_NE(text.str().find("fit error"), std::string::npos);
  EXPECT_NE(text.str().find("bootstrap over jobs"), std::string::npos);
  const auto bad = daemon_->client({"plot", "--table", "--value", "q", "--by", "amplitude_mm", "--mu", "pooled"});
  EXPECT_EQ(bad.exit_code, 2);
  EXPECT_NE(bad.err.find("--value q: with --mu, allowed c, c0, a, v_bar_ref, mu_free"), std::string::npos) << bad.err;
}

TEST_F(StudyTable, ReportWritesEveryFigureAndTheTableOfTableMu) {
  const auto out = *dir_ / "report";
  const auto report = daemon_->client_json({"report", "--by", "amplitude_mm", "--out", out.string(), "--preset",
                                            "small-2d"});
  std::ifstream in(out / "report.md");
  ASSERT_TRUE(in) << report.dump();
  std::stringstream buffer;
  buffer << in.rdbuf();
  const std::string md = buffer.str();
  EXPECT_EQ(report["skipped"], nlohmann::json::array()) << report.dump(2);
  const std::vector<std::string> expected = {
      "v_bar_vs_slope.png", "collapse.png", "table_c_by_amplitude_mm.png", "table_c0_by_amplitude_mm.png",
      "v_t0_vs_slope.png", "h_s_over_h_vs_slope.png", "velocity_profiles.png", "table_mu_free_by_amplitude_mm.png"};
  ASSERT_EQ(report["png"].size(), expected.size()) << report.dump(2);
  for (const auto& name : expected) {
    EXPECT_NE(md.find("](" + name + ")"), std::string::npos) << name;
    EXPECT_TRUE(is_png(out / name)) << name;
  }
  EXPECT_NE(md.find("pileflow report --by amplitude_mm"), std::string::npos);
  // PILEFLOW_TEST_PLOTS=DIR keeps the report (DIR/report/) to look at it.
  if (const char* keep = std::getenv("PILEFLOW_TEST_PLOTS"); keep != nullptr && *keep != '\0') {
    const auto kept = std::filesystem::path(keep) / "report";
    std::filesystem::create_directories(kept);
    std::filesystem::copy(out, kept, std::filesystem::copy_options::recursive |
                                         std::filesystem::copy_options::overwrite_existing);
  }
  // The table in report.md holds table --json's numbers (6 significant digits for values,
  // 2 for errors).
  const auto table = daemon_->client_json({"table", "--by", "amplitude_mm", "--mu", "pooled", "--preset", "small-2d"});
  EXPECT_NE(md.find("mu = " + [&] {
              char text[32];
              std::snprintf(text, sizeof text, "%.6g", table["mu"].get<double>());
              return std::string(text);
            }()),
            std::string::npos)
      << md;
  const std::vector<std::string> columns = {"c", "c0", "a", "v_bar_ref", "mu_free"};
  for (const auto& row : table["rows"]) {
    const std::string key = row["key"]["amplitude_mm"];
    std::smatch line;
    ASSERT_TRUE(std::regex_search(md, line, std::regex("\\n\\| " + std::regex_replace(key, std::regex("\\."), "\\.") +
                                                       " \\|([^\\n]*)")))
        << key;
    std::vector<std::string> cells;
    std::stringstream cells_in(line[1].str());
    std::string cell;
    while (std::getline(cells_in, cell, '|')) cells.push_back(cell);
    // n jobs, n points, then the five values.
    ASSERT_GE(cells.size(), 2 + columns.size()) << line[0];
    EXPECT_EQ(std::stoi(cells[0]), row["n_jobs"].get<int>());
    EXPECT_EQ(std::stoi(cells[1]), row["n_points"].get<int>());
    for (std::size_t k = 0; k < columns.size(); ++k) {
      const std::string& name = columns[k];
      double value = 0, err = 0;
      ASSERT_EQ(std::sscanf(cells[2 + k].c_str(), " %lf ± %lf", &value, &err), 2) << cells[2 + k];
      EXPECT_NEAR(value, row[name].get<double>(), 1e-5 * std::abs(row[name].get<double>())) << name;
      EXPECT_NEAR(err, row[name + "_err"].get<double>(), 0.051 * row[name + "_err"].get<double>()) << name;
    }
  }
}

}  // namespace
}  // namespace pileflow::testing
