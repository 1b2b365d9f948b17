#pragma once
// Files written whole or not at all.
#include <filesystem>
#include <string>

namespace pileflow::util {

// Writes bytes to path atomically and durably (a temporary file beside it, fsync, rename,
// fsync of the directory), so a crash leaves either the old file or the new one. Throws
// std::runtime_error with the errno text.
void write_file_atomically(const std::filesystem::path& path, const std::string& bytes);

}  // namespace pileflow::util
