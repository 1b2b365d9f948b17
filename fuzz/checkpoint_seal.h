#pragma once
// Job checkpoint format 3's envelope (core/job/dem_job.cpp): "PFJ3", the build id and the
// spec hash as length-prefixed strings, the body, then the FNV-1a 64 of all before it.
#include <string>

#include "core/dem/bytes.h"
#include "core/job/spec.h"
#include "core/util/build_info.h"

namespace pileflow::fuzz {

// The tiny 2D pile the checkpoint seeds are taken from (disk radius 6 d).
inline proto::JobSpec tiny_spec() {
  proto::JobSpec s = job::preset("small-2d");
  s.set_disk_radius_mm(3.0);
  s.set_slope_half_window_mm(1.0);
  s.set_column_width_mm(0.5);
  s.set_duration_s(0.25);
  s.set_settle_max_s(0.3);
  return s;
}

constexpr std::uint32_t kJobMagic = 0x334a4650;  // "PFJ3"

inline std::size_t header_size(const proto::JobSpec& spec) {
  return 4 + 8 + util::build_id().size() + 8 + job::spec_hash(spec).size();
}

inline std::string seal(const std::string& body, const proto::JobSpec& spec) {
  dem::ByteWriter out;
  out.put(kJobMagic);
  out.put_string(util::build_id());
  out.put_string(job::spec_hash(spec));
  std::string bytes = out.take() + body;
  const std::uint64_t checksum = job::fnv1a64(bytes.data(), bytes.size());
  bytes.append(reinterpret_cast<const char*>(&checksum), sizeof checksum);
  return bytes;
}

}  // namespace pileflow::fuzz
