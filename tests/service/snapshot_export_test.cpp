// A job's grain snapshots and settled pile kept by a real pileflowd beside its store:
// `pileflow export ID --snapshots vtk|lammps` read back by VTK itself and by a dump parser
// that shares no code with pileflow, compared value by value with the same job run in
// this process; `pileflow export ID --lammps DIR` equal to the files `pileflow run
// --export-lammps` writes for the same job, and run by LAMMPS; the files removed with a
// cancelled job.
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <thread>

#include <gtest/gtest.h>

#include "core/job/lammps_export.h"
#include "core/job/run.h"
#include "core/job/spec.h"
#include "tests/service/harness.h"
#include "tests/support/snapshot_compare.h"

namespace pileflow::testing {
namespace {

namespace fs = std::filesystem;

std::string text_of(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

TEST(SnapshotExport, DaemonKeepsSnapshotsAndTheSettledPileBesideTheStore) {
  TempDir dir;
  Daemon daemon(dir);
  const auto submitted = daemon.client_json(
      {"submit", "--preset", "small-2d", "--set", "duration_s=0.1", "--set", "snapshot_every_s=0.05"});
  const std::int64_t id = submitted["id"];
  const auto job = wait_for_job(daemon, id, 600s);
  ASSERT_EQ(job["state"], "succeeded") << job.dump();

  // The same job in this process (the result does not depend on the threads): its
  // snapshots and its settled pile's LAMMPS files.
  proto::JobSpec spec = job::preset("small-2d");
  job::apply_assignment(spec, "duration_s=0.1");
  job::apply_assignment(spec, "snapshot_every_s=0.05");
  std::vector<interop::GrainSnapshot> frames;
  std::map<std::string, std::string> lammps;
  job::Hooks hooks;
  hooks.snapshot = [&](const interop::GrainSnapshot& s) { frames.push_back(s); };
  hooks.settled = [&](const dem::World& world) { lammps = job::lammps_export(spec, world); };
  const job::Output here = job::run(spec, hooks, {});
  ASSERT_EQ(frames.size(), 3u);

  // Files beside the store, not rows in it, and listed in the job's results.
  const fs::path kept = daemon.database().string() + ".files/job-" + std::to_string(id);
  for (const char* name : {"snapshot-000000.dump.gz", "snapshot-000001.dump.gz", "snapshot-000002.dump.gz",
                           "pile.data", "in.pile"}) {
    EXPECT_TRUE(fs::exists(kept / name)) << name;
  }
  const auto shown = daemon.client_json({"show", std::to_string(id)});
  ASSERT_TRUE(shown.contains("job_files")) << shown.dump();
  EXPECT_EQ(shown["job_files"], nlohmann::json({"in.pile", "pile.data", "snapshot-000000.dump.gz",
                                                 "snapshot-000001.dump.gz", "snapshot-000002.dump.gz"}));

  for (const char* format_name : {"vtk", "lammps"}) {
    const std::string format = format_name;
    const fs::path out = dir / ("export-" + format);
    const auto exported = daemon.client({"export", std::to_string(id), "--out", out.string(), "--snapshots", format});
    ASSERT_EQ(exported.exit_code, 0) << exported.err;
    const auto read = run_program("/usr/bin/python3", {read_snapshots_script(), format, (out / "snapshots").string()});
    ASSERT_EQ(read.exit_code, 0) << read.err << "\n(scripts/setup installs python3-vtk9)";
    SCOPED_TRACE(format);
    expect_same_snapshots(frames, nlohmann::json::parse(read.out), format == "vtk");
  }

  // The settled pile for LAMMPS: the same bytes as the in-process export.
  const fs::path pile = dir / "pile";
  const auto exported = daemon.client({"export", std::to_string(id), "--out", (dir / "export").string(), "--lammps", pile.string()});
  ASSERT_EQ(exported.exit_code, 0) << exported.err;
  ASSERT_EQ(lammps.size(), 2u);
  for (const auto& [name, content] : lammps) EXPECT_EQ(text_of(pile / name), content) << name;
  // LAMMPS runs it: the script as written, for 200 steps instead of the whole job.
  const std::string script = text_of(pile / job::kLammpsInput);
  const auto run_line = script.rfind("\nrun ");
  ASSERT_NE(run_line, std::string::npos);
  std::ofstream(pile / "in.short") << script.substr(0, run_line) << "\nrun 200\n";
  const auto lmp = run_program("/bin/sh", {"-c", "cd " + pile.string() + " && lmp -in in.short -log log.lammps -screen none"});
  ASSERT_EQ(lmp.exit_code, 0) << lmp.out << text_of(pile / "log.lammps");
  const std::string log = text_of(pile / "log.lammps");
  EXPECT_NE(log.find("for 200 steps with"), std::string::npos) << log.substr(log.size() > 3000 ? log.size() - 3000 : 0);
  EXPECT_EQ(log.find("ERROR"), std::string::npos);
}

TEST(SnapshotExport, RefusalsAndFilesRemovedWithACancelledJob) {
  TempDir dir;
  Daemon daemon(dir);
  // A job without snapshots: the export names the field that gives them.
  const std::int64_t plain = daemon.client_json({"submit", "--preset", "small-2d", "--set", "duration_s=0.05"})["id"];
  ASSERT_EQ(wait_for_job(daemon, plain, 600s)["state"], "succeeded");
  const auto none = daemon.client({"export", std::to_string(plain), "--out", (dir / "plain").string(), "--snapshots", "vtk"});
  EXPECT_NE(none.exit_code, 0);
  EXPECT_NE((none.out + none.err).find("snapshot_every_s"), std::string::npos) << none.err;
  const auto bad = daemon.client({"export", std::to_string(plain), "--snapshots", "png"});
  EXPECT_NE(bad.exit_code, 0);

  // A long job with frequent snapshots, cancelled once its first snapshot is on disk.
  const std::int64_t id = daemon.client_json(
      {"submit", "--preset", "small-2d", "--set", "duration_s=20", "--set", "snapshot_every_s=0.01"})["id"];
  const fs::path kept = daemon.database().string() + ".files/job-" + std::to_string(id);
  const auto deadline = std::chrono::steady_clock::now() + 600s;
  while (!fs::exists(kept / "snapshot-000000.dump.gz") && std::chrono::steady_clock::now() < deadline) {
    std::this_thread::sleep_for(100ms);
  }
  ASSERT_TRUE(fs::exists(kept / "snapshot-000000.dump.gz"));
  EXPECT_TRUE(fs::exists(kept / "pile.data"));
  ASSERT_EQ(daemon.client({"cancel", std::to_string(id)}).exit_code, 0);
  ASSERT_EQ(wait_for_job(daemon, id, 600s)["state"], "cancelled");
  EXPECT_FALSE(fs::exists(kept)) << "a cancelled job's files stay behind";
  // The other job's files are untouched.
  EXPECT_TRUE(fs::exists(daemon.database().string() + ".files/job-" + std::to_string(plain) + "/pile.data"));
}

}  // namespace
}  // namespace pileflow::testing
