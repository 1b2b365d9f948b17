#pragma once
// Grain snapshots as files for other tools (core/interop/snapshot.h): `vtk` writes
// snapshot-NNNNNN.vtp per frame and snapshots.pvd over them (ParaView); `lammps` writes
// snapshot-NNNNNN.dump, LAMMPS dump text (OVITO). Used by `pileflow run --out` and
// `pileflow export --snapshots`.
#include <filesystem>
#include <string>
#include <vector>

#include "core/interop/snapshot.h"

namespace pileflow::client {

class SnapshotFiles {
 public:
  // Throws std::invalid_argument for a format other than vtk or lammps.
  SnapshotFiles(std::filesystem::path directory, const std::string& format);
  void write(const interop::GrainSnapshot& snapshot);
  // Writes snapshots.pvd (vtk). Returns every file written.
  std::vector<std::filesystem::path> finish();

 private:
  std::filesystem::path directory_;
  bool vtk_ = true;
  std::vector<interop::PvdEntry> entries_;
  std::vector<std::filesystem::path> written_;
};

// The frames of one stored snapshot file (gzip LAMMPS dump text, as pileflowd keeps them).
interop::GrainSnapshot stored_snapshot(const std::string& name, const std::string& gzip_bytes);

}  // namespace pileflow::client
