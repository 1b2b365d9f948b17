#pragma once
// gzip in memory through zlib: what the daemon stores snapshot frames as, and what the
// dump reader (which reads plain and gzip files alike) reads back.
#include <string>

namespace pileflow::util {

// RFC 1952 gzip stream of the bytes. Throws std::runtime_error on a zlib failure.
std::string gzip(const std::string& bytes);

// The bytes of a gzip (or zlib) stream. Throws std::runtime_error naming what is wrong.
std::string gunzip(const std::string& compressed);

}  // namespace pileflow::util
