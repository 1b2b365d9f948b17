#include "server/job_files.h"

#include <algorithm>
#include <cctype>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include "core/util/files.h"

namespace pileflow::server {

JobFiles::JobFiles(std::filesystem::path directory) : root_(std::move(directory)) {
  std::filesystem::create_directories(root_);
}

std::filesystem::path JobFiles::directory(std::int64_t job_id) const {
  return root_ / ("job-" + std::to_string(job_id));
}

void JobFiles::write(std::int64_t job_id, const std::string& name, const std::string& bytes) const {
  const bool plain = !name.empty() && name[0] != '.' && std::all_of(name.begin(), name.end(), [](char c) {
    return std::isalnum(static_cast<unsigned char>(c)) || c == '-' || c == '_' || c == '.';
  });
  if (!plain) throw std::invalid_argument("a job file name is letters, digits, - _ . (not " + name + ")");
  std::filesystem::create_directories(directory(job_id));
  util::write_file_atomically(directory(job_id) / name, bytes);
}

std::vector<std::string> JobFiles::list(std::int64_t job_id) const {
  std::vector<std::string> names;
  std::error_code missing;
  for (const auto& entry : std::filesystem::directory_iterator(directory(job_id), missing)) {
    const std::string name = entry.path().filename().string();
    const bool temporary = name.size() >= 4 && name.compare(name.size() - 4, 4, ".tmp") == 0;
    if (entry.is_regular_file() && !temporary) {
      names.push_back(name);
    }
  }
  std::sort(names.begin(), names.end());
  return names;
}

std::map<std::string, std::string> JobFiles::read(std::int64_t job_id, const std::vector<std::string>& names) const {
  std::map<std::string, std::string> files;
  for (const auto& name : names) {
    const auto path = directory(job_id) / name;
    std::ifstream in(path, std::ios::binary);
    std::ostringstream bytes;
    bytes << in.rdbuf();
    if (!in) throw std::runtime_error("cannot read " + path.string());
    files.emplace(name, bytes.str());
  }
  return files;
}

void JobFiles::remove(std::int64_t job_id) const {
  std::error_code ignored;
  std::filesystem::remove_all(directory(job_id), ignored);
}

}  // namespace pileflow::server
