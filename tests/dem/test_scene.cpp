// Scene files: an unknown key anywhere is refused with its name (a misspelt key, or a
// contact law this version does not have, must not run with the defaults), and
// removal_radius removes grains that fall off the floor as a job removes them at its disk,
// and removal_depth those under the floor wherever they are.
#include <gtest/gtest.h>

#include <string>

#include <nlohmann/json.hpp>

#include "core/dem/scene.h"

namespace pileflow::dem {
namespace {

using nlohmann::json;

json falling_grain_scene() {
  // One free grain beside a two-grain floor, falling past its edge under gravity.
  return json::parse(R"({"dimension": 3, "gravity": 1.0, "duration": 3.0, "output_interval": 1.0,
                         "grains": [{"x": [3, 0, 0.5], "d": 1.0},
                                    {"x": [0, 0, -0.5], "d": 1.0, "floor": true},
                                    {"x": [1, 0, -0.5], "d": 1.0, "floor": true}]})");
}

// The world after the fall (to t = 3) and one rebuild (where removals happen).
ParsedScene after_fall(const json& scene) {
  ParsedScene parsed = parse_scene(scene, 1);
  parsed.world->prepare();
  parsed.world->advance_to(3.0);
  parsed.world->request_rebuild();
  parsed.world->step();
  return parsed;
}

std::string refusal(const json& scene) {
  try {
    parse_scene(scene, 1);
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "";
}

TEST(Scene, UnknownKeysAreRefusedByName) {
  json top = falling_grain_scene();
  top["durration"] = 1.0;
  EXPECT_NE(refusal(top).find("unknown key durration"), std::string::npos) << refusal(top);

  json contact = falling_grain_scene();
  contact["contact"] = {{"k_n", 1e4}, {"youngs_modulus", 1e6}};  // a Hertz-Mindlin key, the linear law
  const std::string message = refusal(contact);
  EXPECT_NE(message.find("unknown key contact.youngs_modulus (a parameter of the hertz_mindlin law)"),
            std::string::npos)
      << message;
  EXPECT_NE(message.find("k_n"), std::string::npos) << "the allowed keys are listed: " << message;

  json grain = falling_grain_scene();
  grain["grains"][0]["velocity"] = json::array({0, 0, 1});
  EXPECT_NE(refusal(grain).find("unknown key grains[0].velocity"), std::string::npos) << refusal(grain);

  json floor = falling_grain_scene();
  floor["floor"] = {{"amplitude", 0.1}, {"frequncy", 1.0}};
  EXPECT_NE(refusal(floor).find("unknown key floor.frequncy"), std::string::npos) << refusal(floor);

  EXPECT_EQ(refusal(falling_grain_scene()), "");
}

TEST(Scene, RemovalRadiusRemovesGrainsThatFellOffTheFloor) {
  // Free fall from z = 0.5 past the floor's edge: below z = 0 after t = 1 (z = 0.5 - t²/2),
  // 4 d below it at t = 3. With removal_radius 2 the grain (at r = 3) is removed;
  // without it, it is still there at the end.
  const SceneOutput kept = run_scene(falling_grain_scene(), 1);
  EXPECT_EQ(kept.grains, 3U);
  json removing = falling_grain_scene();
  removing["removal_radius"] = 2.0;
  const ParsedScene removed = after_fall(removing);
  EXPECT_EQ(removed.world->removed().count, 1U);
  EXPECT_EQ(removed.world->free_grain_count(), 0U);

  const ParsedScene keeping = after_fall(falling_grain_scene());
  EXPECT_EQ(keeping.world->removed().count, 0U);
  EXPECT_EQ(keeping.world->free_grain_count(), 1U);
}

// A grain under the floor inside the removal radius (one that went round the floor's edge)
// is never removed by the radius, and falls for ever; removal_depth removes it. At t = 3 the
// free fall has it at z = 0.5 - 9/2 = -4 (g = 1): removed below a depth of 3, kept by 5.
TEST(Scene, RemovalDepthRemovesAGrainUnderTheFloorWhereverItIs) {
  json inside = falling_grain_scene();
  inside["removal_radius"] = 5.0;  // r = 3: within it
  EXPECT_EQ(after_fall(inside).world->free_grain_count(), 1U);
  json shallow = inside;
  shallow["removal_depth"] = 3.0;
  const ParsedScene removed = after_fall(shallow);
  EXPECT_EQ(removed.world->removed().count, 1U);
  EXPECT_EQ(removed.world->free_grain_count(), 0U);
  json deep = inside;
  deep["removal_depth"] = 5.0;
  EXPECT_EQ(after_fall(deep).world->free_grain_count(), 1U);
  deep["removal_depth"] = -1.0;
  EXPECT_NE(refusal(deep).find("removal_depth"), std::string::npos) << refusal(deep);
}

}  // namespace
}  // namespace pileflow::dem
