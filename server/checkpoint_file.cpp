#include "server/checkpoint_file.h"

#include <utility>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include "core/job/spec.h"
#include "core/util/files.h"

namespace pileflow::server {
namespace {

constexpr std::string_view kMagic = "pileflow-checkpoint-1\n";

void append_u64(std::string& out, std::uint64_t value) {
  for (int i = 0; i < 8; ++i) out.push_back(static_cast<char>((value >> (8 * i)) & 0xff));
}

std::uint64_t read_u64(std::string_view bytes) {
  std::uint64_t value = 0;
  for (int i = 0; i < 8; ++i) value |= static_cast<std::uint64_t>(static_cast<unsigned char>(bytes[i])) << (8 * i);
  return value;
}

}  // namespace

CheckpointFiles::CheckpointFiles(std::filesystem::path directory) : directory_(std::move(directory)) {
  std::filesystem::create_directories(directory_);
}

std::filesystem::path CheckpointFiles::path(std::int64_t job_id) const {
  return directory_ / ("job-" + std::to_string(job_id) + ".checkpoint");
}

void CheckpointFiles::write(std::int64_t job_id, const std::string& spec_hash,
                            const std::string& checkpoint) const {
  std::string framed(kMagic);
  append_u64(framed, static_cast<std::uint64_t>(job_id));
  framed += spec_hash;
  framed.push_back('\n');
  append_u64(framed, checkpoint.size());
  append_u64(framed, job::fnv1a64(checkpoint.data(), checkpoint.size()));
  framed += checkpoint;
  util::write_file_atomically(path(job_id), framed);
}

CheckpointFiles::Loaded CheckpointFiles::read(std::int64_t job_id, const std::string& spec_hash) const {
  const auto file = path(job_id);
  std::ifstream in(file, std::ios::binary);
  if (!in) return {};
  std::stringstream buffer;
  buffer << in.rdbuf();
  const std::string bytes = buffer.str();
  const std::size_t header = kMagic.size() + 8 + spec_hash.size() + 1 + 16;
  if (bytes.size() < header || std::string_view(bytes).substr(0, kMagic.size()) != kMagic) {
    return {std::nullopt, file.string() + " is not a pileflow checkpoint or is truncated"};
  }
  std::string_view rest = std::string_view(bytes).substr(kMagic.size());
  if (read_u64(rest) != static_cast<std::uint64_t>(job_id)) {
    return {std::nullopt, file.string() + " belongs to another job"};
  }
  rest.remove_prefix(8);
  if (rest.substr(0, spec_hash.size()) != spec_hash || rest[spec_hash.size()] != '\n') {
    return {std::nullopt, file.string() + " was written for another spec"};
  }
  rest.remove_prefix(spec_hash.size() + 1);
  const auto size = read_u64(rest);
  const auto checksum = read_u64(rest.substr(8));
  rest.remove_prefix(16);
  if (rest.size() != size || job::fnv1a64(rest.data(), rest.size()) != checksum) {
    return {std::nullopt, file.string() + " is torn (size or checksum mismatch)"};
  }
  return {std::string(rest), {}};
}

void CheckpointFiles::remove(std::int64_t job_id) const {
  std::error_code ignored;
  std::filesystem::remove(path(job_id), ignored);
  std::filesystem::remove(path(job_id).string() + ".tmp", ignored);
}

}  // namespace pileflow::server
