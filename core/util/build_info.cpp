#include "core/util/build_info.h"

namespace pileflow::util {

std::string version_text(const std::string& program) {
  const BuildInfo& b = build_info();
  return program + " " + b.version + "\n" + "revision: " + b.revision + "\n" + "compiler: " + b.compiler + "\n" +
         "flags: " + b.flags + "\n" + "build type: " + b.build_type + "\n" +
         "physics version: " + std::to_string(b.physics_version) + "\n";
}

const std::string& build_id() {
  static const std::string id = [] {
    const BuildInfo& b = build_info();
    return b.version + "|" + b.revision + "|" + b.compiler + "|" + b.flags + "|physics " +
           std::to_string(b.physics_version);
  }();
  return id;
}

}  // namespace pileflow::util
