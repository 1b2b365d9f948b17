#pragma once
// Compares grain snapshots read back by tests/support/read_snapshots.py (VTK's own reader,
// or a LAMMPS dump parser that shares no code with pileflow) with the snapshots the job
// handed out in memory: every value, exactly (the files hold 17 significant digits, which
// give the same double back).
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "core/interop/snapshot.h"

namespace pileflow::testing {

inline std::string read_snapshots_script() { return std::string(PILEFLOW_SOURCE_DIR) + "/tests/support/read_snapshots.py"; }

inline void expect_same_snapshots(const std::vector<interop::GrainSnapshot>& expected, const nlohmann::json& read,
                                  bool vtk) {
  ASSERT_EQ(read.size(), expected.size());
  for (std::size_t k = 0; k < expected.size(); ++k) {
    const interop::GrainSnapshot& e = expected[k];
    const nlohmann::json& f = read[k];
    SCOPED_TRACE("frame " + std::to_string(k) + " (" + f["file"].get<std::string>() + ")");
    EXPECT_EQ(f["file"].get<std::string>(), interop::snapshot_stem(e.index) + (vtk ? ".vtp" : ".dump"));
    EXPECT_EQ(f["t_s"].get<double>(), e.t_s);
    if (vtk) {
      EXPECT_EQ(f["pvd_t_s"].get<double>(), e.t_s);
      EXPECT_EQ(f["verts"].get<std::size_t>(), e.size());
    }
    EXPECT_EQ(f["step"].get<std::uint64_t>(), e.step);
    ASSERT_EQ(f["id"].size(), e.size());
    std::size_t mismatches = 0;
    auto column = [&](const char* name, const std::vector<double>& values) {
      const auto& got = f[name];
      ASSERT_EQ(got.size(), values.size()) << name;
      for (std::size_t i = 0; i < values.size(); ++i) {
        if (got[i].get<double>() != values[i] && ++mismatches < 5) {
          ADD_FAILURE() << name << "[" << i << "] read " << got[i].get<double>() << ", the job had " << values[i];
        }
      }
    };
    for (std::size_t i = 0; i < e.size(); ++i) {
      if (f["id"][i].get<std::uint64_t>() != e.id[i] || f["floor"][i].get<int>() != e.floor[i]) ++mismatches;
    }
    column("x", e.x), column("y", e.y), column("z", e.z);
    column("vx", e.vx), column("vy", e.vy), column("vz", e.vz);
    column("wx", e.wx), column("wy", e.wy), column("wz", e.wz);
    column("diameter", e.diameter);
    if (vtk) {
      std::vector<double> radius;
      for (double d : e.diameter) radius.push_back(0.5 * d);
      column("radius", radius);
    }
    EXPECT_EQ(mismatches, 0u);
  }
}

}  // namespace pileflow::testing
