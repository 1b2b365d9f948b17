#pragma once
// Checkpoint files: the core's opaque checkpoint bytes framed with the job id, the spec
// hash and a checksum, written atomically (temporary file, fsync, rename, fsync of the
// directory) so a crash leaves either the previous checkpoint or the new one.
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>

namespace pileflow::server {

class CheckpointFiles {
 public:
  explicit CheckpointFiles(std::filesystem::path directory);

  void write(std::int64_t job_id, const std::string& spec_hash, const std::string& checkpoint) const;

  struct Loaded {
    std::optional<std::string> checkpoint;  // empty when there is none or it was refused
    std::string problem;                    // why a file present was refused
  };
  // A file that is torn, for another job or another spec is refused, never resumed from.
  Loaded read(std::int64_t job_id, const std::string& spec_hash) const;

  void remove(std::int64_t job_id) const;
  std::filesystem::path path(std::int64_t job_id) const;
  const std::filesystem::path& directory() const { return directory_; }

 private:
  std::filesystem::path directory_;
};

}  // namespace pileflow::server
