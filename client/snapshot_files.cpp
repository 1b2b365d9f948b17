#include "client/snapshot_files.h"

#include <unistd.h>

#include <cstdlib>
#include <stdexcept>
#include <string>

#include "core/util/gzip.h"
#include "core/util/files.h"

namespace pileflow::client {

namespace fs = std::filesystem;

SnapshotFiles::SnapshotFiles(fs::path directory, const std::string& format) : directory_(std::move(directory)) {
  if (format != "vtk" && format != "lammps") {
    throw std::invalid_argument("invalid --snapshots = " + format + ": allowed vtk or lammps");
  }
  vtk_ = format == "vtk";
  fs::create_directories(directory_);
}

void SnapshotFiles::write(const interop::GrainSnapshot& snapshot) {
  const std::string stem = interop::snapshot_stem(snapshot.index);
  const fs::path path = directory_ / (stem + (vtk_ ? ".vtp" : ".dump"));
  util::write_file_atomically(path, vtk_ ? interop::snapshot_vtp(snapshot) : interop::snapshot_dump(snapshot));
  written_.push_back(path);
  if (vtk_) entries_.push_back({snapshot.t_s, path.filename().string()});
}

std::vector<fs::path> SnapshotFiles::finish() {
  if (vtk_) {
    const fs::path pvd = directory_ / "snapshots.pvd";
    util::write_file_atomically(pvd, interop::snapshot_pvd(entries_));
    written_.push_back(pvd);
  }
  return written_;
}

interop::GrainSnapshot stored_snapshot(const std::string& name, const std::string& gzip_bytes) {
  // "snapshot-NNNNNN.dump.gz": the index is in the name.
  const std::string prefix = "snapshot-", suffix = ".dump.gz";
  if (name.size() != prefix.size() + 6 + suffix.size() || name.rfind(prefix, 0) != 0 ||
      name.compare(name.size() - suffix.size(), suffix.size(), suffix) != 0) {
    throw std::runtime_error("pileflowd sent a snapshot file named '" + name + "' (expected snapshot-NNNNNN.dump.gz)");
  }
  const auto index = static_cast<std::uint32_t>(std::stoul(name.substr(prefix.size(), 6)));
  // The reader reads files: the frame goes through a temporary one.
  char path[] = "/tmp/pileflow-snapshot-XXXXXX";
  const int fd = ::mkstemp(path);
  if (fd < 0) throw std::runtime_error("cannot create a temporary file for " + name);
  ::close(fd);
  try {
    util::write_file_atomically(path, util::gunzip(gzip_bytes));
    const auto frames = interop::read_lammps_dump(path);
    ::unlink(path);
    if (frames.size() != 1) throw std::runtime_error(name + " holds " + std::to_string(frames.size()) + " frames, not 1");
    return interop::snapshot_from_dump(frames.front(), index);
  } catch (...) {
    ::unlink(path);
    throw;
  }
}

}  // namespace pileflow::client
