#pragma once
// Explicit scenes in the core's dimensionless units, for checking the contact law against
// analytic cases (`pileflow run --scene FILE.json`). The JSON format is documented in
// docs/scene-format.md.
#include <memory>
#include <string>

#include <nlohmann/json.hpp>

#include "core/dem/world.h"

namespace pileflow::dem {

struct Scene {
  WorldConfig config;
  double duration = 1.0;
  double output_interval = 0.01;
  double collision_time = 0.0;
};

struct ParsedScene {
  Scene scene;
  std::unique_ptr<World> world;  // grains added in file order, so id = index in "grains"
};

// Parses and validates a scene; throws std::invalid_argument naming the field, the value
// and what is allowed.
ParsedScene parse_scene(const nlohmann::json& scene, int threads);

struct SceneOutput {
  std::string trajectory_csv;  // t,id,x,y,z,vx,vy,vz,wx,wy,wz
  std::string energy_csv;      // t,kinetic,rotational,potential,elastic,contacts
  std::uint64_t steps = 0;
  std::size_t grains = 0;
  double simulated = 0.0;
  std::string state_hash;
};

// Runs the scene for its duration, sampling every output_interval from t = 0.
SceneOutput run_scene(const nlohmann::json& scene, int threads);

}  // namespace pileflow::dem
