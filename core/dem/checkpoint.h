#pragma once
// Checkpoint and restart of a World: the whole state (grains, contact histories and
// neighbour lists, time, floor phase) as bytes. Restoring and stepping gives exactly the
// state of the uninterrupted run. Writing the bytes to disk is the caller's job.
#include <string>
#include <string_view>

#include "core/dem/bytes.h"
#include "core/dem/world.h"

namespace pileflow::dem {

struct WorldCodec {
  static void write(const World& world, ByteWriter& out);
  static World read(ByteReader& in, int threads);
};

std::string serialize_world(const World& world);
World deserialize_world(std::string_view bytes, int threads);

}  // namespace pileflow::dem
