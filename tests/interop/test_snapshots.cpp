// Grain snapshots (spec snapshot_every_s): the frames a job hands out, the files
// `pileflow run --out DIR --set snapshot_every_s=S` writes, read back by VTK itself
// (Debian python3-vtk9) and compared value by value; the LAMMPS dump form read back by
// our own dump reader; and the spec field's validation and hash.
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>

#include "core/interop/lammps_dump.h"
#include "core/interop/snapshot.h"
#include "core/job/run.h"
#include "core/job/spec.h"
#include "tests/support/shell.h"
#include "tests/support/snapshot_compare.h"

namespace pileflow::interop {
namespace {

namespace fs = std::filesystem;

proto::JobSpec short_spec(double every) {
  proto::JobSpec spec = job::preset("small-2d");
  spec.set_duration_s(0.1);
  spec.set_snapshot_every_s(every);
  return spec;
}

TEST(Snapshots, DumpTextReadsBackToTheSameSnapshot) {
  GrainSnapshot s;
  s.index = 7;
  s.step = 123456;
  s.t_s = 0.1 + 1e-17;  // not a short decimal: needs all 17 digits
  for (std::uint64_t i = 0; i < 5; ++i) {
    const double u = std::sqrt(2.0) * static_cast<double>(i + 1);
    s.id.push_back(100 + i);
    s.floor.push_back(i % 2);
    s.x.push_back(u), s.y.push_back(-u / 3.0), s.z.push_back(std::exp(u) * 1e-9);
    s.vx.push_back(1.0 / u), s.vy.push_back(-0.0), s.vz.push_back(u * 1e300);
    s.wx.push_back(std::nextafter(u, 0.0)), s.wy.push_back(1e-300), s.wz.push_back(-u);
    s.diameter.push_back(0.5 / std::sqrt(static_cast<double>(i + 1)));
  }
  const fs::path path = fs::temp_directory_path() / ("pileflow-snapshot-" + std::to_string(::getpid()) + ".dump");
  std::ofstream(path) << snapshot_dump(s);
  const auto frames = read_lammps_dump(path.string());
  fs::remove(path);
  ASSERT_EQ(frames.size(), 1u);
  const GrainSnapshot back = snapshot_from_dump(frames[0], 7);
  EXPECT_EQ(back.step, s.step);
  EXPECT_EQ(back.t_s, s.t_s);
  EXPECT_EQ(back.id, s.id);
  EXPECT_EQ(back.floor, s.floor);
  using Column = const std::vector<double> GrainSnapshot::*;
  for (Column c : {&GrainSnapshot::x, &GrainSnapshot::y, &GrainSnapshot::z, &GrainSnapshot::vx, &GrainSnapshot::vy,
                   &GrainSnapshot::vz, &GrainSnapshot::wx, &GrainSnapshot::wy, &GrainSnapshot::wz,
                   &GrainSnapshot::diameter}) {
    EXPECT_EQ(back.*c, s.*c);
  }
  // The box holds every grain whole.
  for (std::size_t i = 0; i < s.size(); ++i) {
    EXPECT_LE(frames[0].box_lo[0], s.x[i] - 0.5 * s.diameter[i]);
    EXPECT_GE(frames[0].box_hi[0], s.x[i] + 0.5 * s.diameter[i]);
  }
}

TEST(Snapshots, SpecFieldIsValidatedAndEntersTheHash) {
  proto::JobSpec spec = short_spec(0.05);
  EXPECT_NO_THROW(job::validate(spec));
  spec.set_snapshot_every_s(-1.0);
  try {
    job::validate(spec);
    ADD_FAILURE() << "snapshot_every_s = -1 accepted";
  } catch (const job::SpecError& e) {
    EXPECT_EQ(e.field(), "snapshot_every_s");
    EXPECT_NE(std::string(e.what()).find("-1"), std::string::npos) << e.what();
  }
  spec.set_snapshot_every_s(1e-4);
  spec.set_duration_s(100.0);  // 1e6 frames
  EXPECT_THROW(job::validate(spec), job::SpecError);
  proto::JobSpec ndt = job::preset("small-2d");
  ndt.set_model(proto::MODEL_NDT);
  ndt.set_snapshot_every_s(0.1);
  EXPECT_THROW(job::validate(ndt), job::SpecError);
  // Part of the hash: a job without snapshots must not stand in for one with them.
  EXPECT_NE(job::spec_hash(short_spec(0.05)), job::spec_hash(short_spec(0.0)));
  EXPECT_NE(job::spec_hash(short_spec(0.05)), job::spec_hash(short_spec(0.025)));
}

TEST(Snapshots, RunWritesVtkThatVtkReadsBackValueForValue) {
  // The frames in memory: every grain, at t = k * 0.05 s after the ramp, k = 0, 1, 2.
  std::vector<GrainSnapshot> frames;
  job::Hooks hooks;
  hooks.snapshot = [&](const GrainSnapshot& s) { frames.push_back(s); };
  const proto::JobSpec spec = short_spec(0.05);
  const job::Output with = job::run(spec, hooks, {});
  ASSERT_EQ(frames.size(), 3u);
  // Taking snapshots only reads the grains: the same run without them ends in the same state.
  const job::Output without = job::run(short_spec(0.0), {}, {});
  EXPECT_EQ(with.result.state_hash(), without.result.state_hash());
  ASSERT_TRUE(with.summary.contains("snapshots"));
  EXPECT_EQ(with.summary["snapshots"]["frames"].size(), 3u);
  std::size_t floor_grains = 0;
  for (std::size_t k = 0; k < frames.size(); ++k) {
    EXPECT_EQ(frames[k].index, k);
    // The step nearest k * 0.05 s: within half a time step, far below 1e-4 s (dt is
    // t_col / 20, about 1e-5 s for small-2d).
    EXPECT_NEAR(frames[k].t_s, 0.05 * static_cast<double>(k), 1e-4);
    if (k > 0) {
      EXPECT_GT(frames[k].step, frames[k - 1].step);
    }
    for (std::size_t i = 0; i < frames[k].size(); ++i) {
      EXPECT_EQ(frames[k].y[i], 0.0) << "a 2D job lies in the x-z plane";
      floor_grains += frames[k].floor[i];
    }
  }
  EXPECT_GT(floor_grains, 0u) << "the floor's grains are in the snapshots, flagged";
  for (const auto& f : frames) {
    // Every free grain still on the disk: between the grains filled and those less the
    // ones removed by the end.
    std::size_t free = 0;
    for (auto flag : f.floor) free += flag == 0;
    EXPECT_LE(free, with.result.grains_initial());
    EXPECT_GE(free, with.result.grains_initial() - with.result.grains_removed());
  }

  const fs::path dir = fs::temp_directory_path() / ("pileflow-snapshots-" + std::to_string(::getpid()));
  fs::remove_all(dir);
  const std::string pileflow = std::string(PILEFLOW_BUILD_DIR) + "/pileflow ";
  const auto run = testing::shell(pileflow + "run --preset small-2d --set duration_s=0.1 --set snapshot_every_s=0.05 --out " +
                                  dir.string());
  ASSERT_EQ(run.status, 0) << run.out;
  ASSERT_TRUE(fs::exists(dir / "snapshots" / "snapshots.pvd"));
  const auto read = testing::shell("/usr/bin/python3 " + testing::read_snapshots_script() + " vtk " + (dir / "snapshots").string());
  ASSERT_EQ(read.status, 0) << read.out << "\n(scripts/setup installs python3-vtk9)";
  testing::expect_same_snapshots(frames, nlohmann::json::parse(read.out), true);

  // Without --out there is nowhere to put them: refused before the run.
  const auto refused = testing::shell(pileflow + "run --preset small-2d --set snapshot_every_s=0.05");
  EXPECT_NE(refused.status, 0);
  EXPECT_NE(refused.out.find("needs --out"), std::string::npos) << refused.out;
  const auto bad_format = testing::shell(pileflow + "run --preset small-2d --snapshots xyz --out " + dir.string());
  EXPECT_NE(bad_format.status, 0);
  EXPECT_NE(bad_format.out.find("--snapshots = xyz"), std::string::npos) << bad_format.out;
  fs::remove_all(dir);
}

}  // namespace
}  // namespace pileflow::interop
