#pragma once
// A job's files that are too large for SQLite rows, kept beside the store as checkpoints
// are (STORE.files/job-ID/): its grain snapshots (snapshot-NNNNNN.dump.gz, gzip LAMMPS
// dump text) and its settled pile for LAMMPS (pile.data, in.pile). Each file is written
// atomically; a job's directory is removed when the job fails or is cancelled.
#include <cstdint>
#include <filesystem>
#include <map>
#include <string>
#include <vector>

namespace pileflow::server {

class JobFiles {
 public:
  explicit JobFiles(std::filesystem::path directory);

  // name: letters, digits, '-', '_', '.'; not starting with '.'.
  void write(std::int64_t job_id, const std::string& name, const std::string& bytes) const;
  // The job's file names, sorted; empty when it has none.
  std::vector<std::string> list(std::int64_t job_id) const;
  // The named files' contents; throws std::runtime_error when one cannot be read.
  std::map<std::string, std::string> read(std::int64_t job_id, const std::vector<std::string>& names) const;
  void remove(std::int64_t job_id) const;
  std::filesystem::path directory(std::int64_t job_id) const;
  const std::filesystem::path& root() const { return root_; }

 private:
  std::filesystem::path root_;
};

inline bool is_snapshot_file(const std::string& name) {
  return name.rfind("snapshot-", 0) == 0 && name.size() > 8 && name.compare(name.size() - 8, 8, ".dump.gz") == 0;
}

}  // namespace pileflow::server
