// What a user reads: the table's n, errors and flags; ls and show naming what differs from
// the preset; one exit status for each kind of error. A real pileflowd on loopback serves a
// real SQLite store that the test fills with known fit values through the Store API, so
// every expected mean below is plain arithmetic on those values.
#include <chrono>
#include <cmath>
#include <fstream>

#include <gtest/gtest.h>

#include "core/job/spec.h"
#include "server/store.h"
#include "server/table.h"
#include "tests/service/harness.h"

namespace pileflow::testing {
namespace {

proto::JobSpec spec_with(std::uint64_t seed, double restitution) {
  auto spec = job::preset("small-2d");
  spec.set_seed(seed);
  spec.set_restitution(restitution);
  return spec;
}

// A result whose ndt_bulk fit gave c (NaN: the fit failed, with that note) with R² and
// standard error as given; the other fits are not part of it.
job::Output output_with(double c, double r_squared, double std_error, const std::string& note = "") {
  job::Output output;
  output.result.set_state_hash("00000000deadbeef");
  output.result.set_repose_slope(0.4);
  auto* fit = output.result.add_fits();
  fit->set_name("ndt_bulk");
  for (const auto& [name, value] : {std::pair<std::string, double>{"c", c}, {"mu", std::isfinite(c) ? 0.5 : NAN}}) {
    auto* p = fit->add_parameters();
    p->set_name(name);
    p->set_value(value);
    p->set_std_error(std_error);
  }
  fit->set_points_used(std::isfinite(c) ? 12 : 1);
  fit->set_r_squared(r_squared);
  fit->set_json(nlohmann::json{{"ok", std::isfinite(c)}, {"note", note}}.dump());
  output.files["measurements.csv"] = "t_s,r_mm,h_mm,slope,q_mm2_s,v_bar_mm_s,v_t0_mm_s,h_s_mm\n0.1,2.5,3,0.3,1,0.5,,1\n";
  output.files["profiles.csv"] = "t_s,h_0\n0,1\n";
  return output;
}

// Jobs 1-4 at restitution 0.9: c = 0.10, 0.12 (good fits), 0.50 with R² = -0.09 (explains
// less than a constant) and a failed fit. Job 5 at restitution 0.7: one good fit.
void fill_store(const TempDir& dir) {
  server::Store store(dir / "pileflow.sqlite");
  const std::vector<std::pair<double, job::Output>> jobs = {
      {0.9, output_with(0.10, 0.95, 0.01)},
      {0.9, output_with(0.12, 0.90, 0.03)},
      {0.9, output_with(0.50, -0.09, 0.2)},
      {0.9, output_with(NAN, NAN, NAN, "the solver did not converge")},
      {0.7, output_with(0.08, 0.80, 0.004)}};
  std::uint64_t seed = 1;
  for (const auto& [restitution, output] : jobs) {
    const auto id = store.submit({spec_with(seed++, restitution)}, "tester", false)[0].id;
    store.start(id);
    store.finish_succeeded(id, output);
  }
}

TEST(Presentation, TableFlagsFailedAndNegativeR2FitsAndLeavesThemOutOfTheMean) {
  TempDir dir;
  fill_store(dir);
  Daemon daemon(dir);
  const auto table = daemon.client_json({"table", "--by", "restitution"});
  ASSERT_EQ(table["rows"].size(), 2u);
  const auto& row = table["rows"][1];  // 0.9 (rows sort by value)
  EXPECT_EQ(row["key"]["restitution"], "0.9");
  EXPECT_EQ(row["count"], 4);
  const auto& c = row["values"]["ndt_bulk.c"];
  EXPECT_EQ(c["n"], 2);
  EXPECT_NEAR(c["mean"].get<double>(), 0.11, 1e-12);                    // (0.10 + 0.12) / 2
  EXPECT_NEAR(c["sd"].get<double>(), std::sqrt(0.0002), 1e-12);        // sample sd of 0.10, 0.12
  EXPECT_NEAR(c["fit_error"].get<double>(), 0.02, 1e-12);              // (0.01 + 0.03) / 2
  ASSERT_EQ(c["left_out"].size(), 1u);
  EXPECT_EQ(c["left_out"][0]["job"], 3);
  EXPECT_DOUBLE_EQ(c["left_out"][0]["r_squared"].get<double>(), -0.09);
  EXPECT_EQ(c["failed"], nlohmann::json::array({4}));
  // Asked for, the poor fit is averaged in: (0.10 + 0.12 + 0.50) / 3.
  const auto with_poor = daemon.client_json({"table", "--by", "restitution", "--include-poor-fits"});
  EXPECT_NEAR(with_poor["rows"][1]["values"]["ndt_bulk.c"]["mean"].get<double>(), 0.72 / 3, 1e-12);
  EXPECT_EQ(with_poor["rows"][1]["values"]["ndt_bulk.c"]["n"], 3);

  const auto text = daemon.client({"table", "--by", "restitution"});
  ASSERT_EQ(text.exit_code, 0) << text.err;
  EXPECT_NE(text.out.find("0.11 ± 0.01414 [2/4]"), std::string::npos) << text.out;
  EXPECT_NE(text.out.find("0.08 ± 0.004* [1]"), std::string::npos) << text.out;  // one fit: its own error
  EXPECT_NE(text.out.find("job 3 c = 0.5: R² = -0.09 < 0, left out of the mean"), std::string::npos) << text.out;
  EXPECT_NE(text.out.find("job 4 c: NOT FITTED: the solver did not converge"), std::string::npos) << text.out;
  EXPECT_NE(text.out.find("Columns:"), std::string::npos) << text.out;
  const auto all = daemon.client({"table"});
  EXPECT_NE(all.out.find("all 5 succeeded jobs averaged in one row"), std::string::npos) << all.out;
  const auto help = daemon.client({"table", "--help"});
  EXPECT_EQ(help.exit_code, 0);
  EXPECT_NE(help.out.find("c(mu=tan)"), std::string::npos) << help.out;

  // show names the failure and the poor fit; --json carries ok and note.
  const auto failed = daemon.client({"show", "4"});
  EXPECT_NE(failed.out.find("NOT FITTED: the solver did not converge"), std::string::npos) << failed.out;
  EXPECT_EQ(failed.out.find("nan ± nan"), std::string::npos) << failed.out;
  const auto poor = daemon.client({"show", "3"});
  EXPECT_NE(poor.out.find("POOR FIT: R² = -0.09 < 0"), std::string::npos) << poor.out;
  const auto json = daemon.client_json({"show", "4"});
  EXPECT_EQ(json["fits"]["ndt_bulk"]["ok"], false);
  EXPECT_EQ(json["fits"]["ndt_bulk"]["note"], "the solver did not converge");
  EXPECT_EQ(daemon.terminate(), 0);
}

TEST(Presentation, LsAndShowNameTheFieldsThatDifferFromThePreset) {
  TempDir dir;
  fill_store(dir);
  Daemon daemon(dir);
  const auto ls = daemon.client({"ls"});
  ASSERT_EQ(ls.exit_code, 0) << ls.err;
  EXPECT_NE(ls.out.find("restitution=0.7 seed=5"), std::string::npos) << ls.out;
  EXPECT_NE(ls.out.find("restitution=0.9 seed=2"), std::string::npos) << ls.out;
  const auto listed = daemon.client_json({"ls", "--where", "restitution=0.9", "--where", "seed=2"});
  ASSERT_EQ(listed.size(), 1u);
  EXPECT_EQ(listed[0]["id"], 2);
  EXPECT_EQ(listed[0]["differs"]["restitution"], "0.9");
  EXPECT_EQ(daemon.client_json({"ls", "--where", "restitution=0.90"}).size(), 4u);
  const auto typo = daemon.client({"ls", "--where", "restitusion=0.9"});
  EXPECT_EQ(typo.exit_code, 2);
  EXPECT_NE(typo.err.find("did you mean restitution?"), std::string::npos) << typo.err;
  const auto show = daemon.client({"show", "5"});
  EXPECT_NE(show.out.find("differs from the preset: restitution=0.7 seed=5"), std::string::npos) << show.out;

  const auto presets = daemon.client({"presets", "small-2d"});
  ASSERT_EQ(presets.exit_code, 0) << presets.err;
  EXPECT_NE(presets.out.find("disk_radius_mm        10           mm"), std::string::npos) << presets.out;
  EXPECT_NE(presets.out.find("amplitude_mm          0.04         mm"), std::string::npos) << presets.out;
  EXPECT_EQ(daemon.client({"presets", "huge-2d"}).exit_code, 2);
  EXPECT_EQ(daemon.terminate(), 0);
}

// README.md "Exit statuses": 0 ok, 1 failed, 2 bad input, 3 job failed, 4 not found,
// 5 refused, 6 no daemon.
TEST(Presentation, EveryCommandReturnsTheDocumentedExitStatusForEachKindOfError) {
  TempDir dir;
  fill_store(dir);
  Daemon daemon(dir);
  // Bad input: the same mistake gives 2 whichever command makes it.
  for (const std::vector<std::string>& args :
       {std::vector<std::string>{"run", "--preset", "small-2d", "--set", "restitusion=0.7"},
        {"submit", "--preset", "small-2d", "--set", "restitusion=0.7"},
        {"sweep", "--preset", "small-2d", "--set", "restitusion=0.7,0.8"},
        {"plan", "--preset", "small-2d", "--set", "restitusion=0.7"},
        {"submit", "--preset", "small-2d", "--set", "restitution=1.5"},
        {"submit", "--preset", "huge-2d"},
        {"show", "abc"},
        {"ls", "--no-such-option"},
        {"table", "--by", "no_such_field"},
        {"analyze", (dir / "missing.csv").string()}}) {
    const auto result = daemon.client(args);
    EXPECT_EQ(result.exit_code, 2) << args[0] << " " << args.back() << ": " << result.err;
  }
  const auto typo = daemon.client({"submit", "--preset", "small-2d", "--set", "restitusion=0.7"});
  EXPECT_NE(typo.err.find("did you mean restitution?"), std::string::npos) << typo.err;
  // Not found.
  for (const std::vector<std::string>& args : {std::vector<std::string>{"show", "4242"}, {"export", "4242"},
                                               {"cancel", "4242"}, {"wait", "4242"}}) {
    EXPECT_EQ(daemon.client(args).exit_code, 4) << args[0];
  }
  // Refused: another owner's job, or one that has already ended.
  EXPECT_EQ(daemon.client({"cancel", "1"}, {{"PILEFLOW_USER", "bob"}}).exit_code, 5);
  EXPECT_EQ(daemon.client({"cancel", "1"}).exit_code, 5);
  EXPECT_EQ(daemon.client({"--help"}).exit_code, 0);
  // The work cannot be done: the output directory cannot be made (a file is in the way).
  { std::ofstream(dir / "a-file") << "x"; }
  const auto unwritable = daemon.client({"export", "1", "--out", (dir / "a-file" / "job1").string()});
  EXPECT_EQ(unwritable.exit_code, 1) << unwritable.err;
  EXPECT_EQ(daemon.terminate(), 0);

  // No daemon: 6, and fast when nothing listens (the default timeouts, 3 tries of 2.5 s).
  const auto started = std::chrono::steady_clock::now();
  const auto none = run_program(build_path("pileflow"), {"ls"}, {{"PILEFLOW_ENDPOINT", daemon.endpoint()}});
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
  EXPECT_EQ(none.exit_code, 6) << none.err;
  EXPECT_NE(none.err.find("connection refused"), std::string::npos) << none.err;
  EXPECT_LT(seconds, 2.0) << none.err;
  std::printf("no daemon: exit %d after %.2f s\n", none.exit_code, seconds);
}

}  // namespace
}  // namespace pileflow::testing
