#include "core/util/gzip.h"

#include <zlib.h>

#include <stdexcept>

namespace pileflow::util {

std::string gzip(const std::string& bytes) {
  z_stream z{};
  // windowBits 15 + 16: a gzip header and trailer instead of zlib's.
  if (deflateInit2(&z, Z_DEFAULT_COMPRESSION, Z_DEFLATED, 15 + 16, 8, Z_DEFAULT_STRATEGY) != Z_OK) {
    throw std::runtime_error("zlib: cannot start compressing");
  }
  std::string out(deflateBound(&z, static_cast<uLong>(bytes.size())) + 32, '\0');
  z.next_in = reinterpret_cast<Bytef*>(const_cast<char*>(bytes.data()));
  z.avail_in = static_cast<uInt>(bytes.size());
  z.next_out = reinterpret_cast<Bytef*>(out.data());
  z.avail_out = static_cast<uInt>(out.size());
  const int code = deflate(&z, Z_FINISH);
  const auto produced = z.total_out;
  deflateEnd(&z);
  if (code != Z_STREAM_END) throw std::runtime_error("zlib: cannot compress " + std::to_string(bytes.size()) + " bytes");
  out.resize(produced);
  return out;
}

std::string gunzip(const std::string& compressed) {
  z_stream z{};
  // windowBits 15 + 32: gzip or zlib header, detected.
  if (inflateInit2(&z, 15 + 32) != Z_OK) throw std::runtime_error("zlib: cannot start decompressing");
  z.next_in = reinterpret_cast<Bytef*>(const_cast<char*>(compressed.data()));
  z.avail_in = static_cast<uInt>(compressed.size());
  std::string out;
  char buffer[1 << 16];
  int code = Z_OK;
  while (code != Z_STREAM_END) {
    z.next_out = reinterpret_cast<Bytef*>(buffer);
    z.avail_out = sizeof buffer;
    code = inflate(&z, Z_NO_FLUSH);
    if (code != Z_OK && code != Z_STREAM_END) {
      inflateEnd(&z);
      throw std::runtime_error(std::string("not a complete gzip stream (zlib: ") + (z.msg ? z.msg : "error") + ")");
    }
    out.append(buffer, sizeof buffer - z.avail_out);
    if (code == Z_OK && z.avail_in == 0 && z.avail_out != 0) {
      inflateEnd(&z);
      throw std::runtime_error("not a complete gzip stream (it ends early)");
    }
  }
  inflateEnd(&z);
  return out;
}

}  // namespace pileflow::util
