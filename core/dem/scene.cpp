#include "core/dem/scene.h"

#include <cmath>
#include <cstdio>
#include <initializer_list>
#include <numbers>
#include <stdexcept>

namespace pileflow::dem {
namespace {

using nlohmann::json;

[[noreturn]] void refuse(const std::string& field, const std::string& value, const std::string& allowed) {
  throw std::invalid_argument("scene: invalid " + field + " = " + value + ": allowed " + allowed);
}

double number(const json& object, const std::string& key, const std::string& path, double fallback,
              double lo, double hi) {
  const std::string field = path.empty() ? key : path + "." + key;
  if (!object.contains(key)) return fallback;
  const json& v = object.at(key);
  if (!v.is_number()) refuse(field, v.dump(), "a number");
  const double x = v.get<double>();
  if (!std::isfinite(x) || x < lo || x > hi) {
    refuse(field, v.dump(), "[" + json(lo).dump() + ", " + json(hi).dump() + "]");
  }
  return x;
}

Vec3 vector3(const json& grain, const std::string& key, const std::string& path, bool required) {
  const std::string field = path + "." + key;
  if (!grain.contains(key)) {
    if (required) refuse(field, "missing", "an array of 3 numbers");
    return {};
  }
  const json& v = grain.at(key);
  if (!v.is_array() || v.size() != 3 || !v[0].is_number() || !v[1].is_number() || !v[2].is_number()) {
    refuse(field, v.dump(), "an array of 3 numbers");
  }
  const Vec3 out{v[0].get<double>(), v[1].get<double>(), v[2].get<double>()};
  if (!std::isfinite(dot(out, out))) refuse(field, v.dump(), "finite numbers");
  return out;
}

// Every key of `object` must be one of `allowed`: a misspelt key would otherwise run with
// its default without a word.
void refuse_unknown_keys(const json& object, const std::string& path, std::initializer_list<const char*> allowed) {
  if (!object.is_object()) refuse(path.empty() ? "scene" : path, object.dump().substr(0, 60), "a JSON object");
  for (const auto& item : object.items()) {
    bool known = false;
    for (const char* key : allowed) known = known || item.key() == key;
    if (known) continue;
    std::string names;
    for (const char* key : allowed) names += std::string(names.empty() ? "" : ", ") + key;
    throw std::invalid_argument("scene: unknown key " + (path.empty() ? "" : path + ".") + item.key() +
                                ": allowed keys " + names);
  }
}

// The "contact" object: "law" (default linear) and that law's parameters, each defaulting
// to ContactParameters, checked by the one validator (validate_contact).
ContactParameters contact_parameters(const json& contact) {
  if (!contact.is_object()) refuse("contact", contact.dump().substr(0, 60), "a JSON object");
  ContactParameters p;
  if (contact.contains("law")) {
    const json& name = contact.at("law");
    const auto law = name.is_string() ? law_by_name(name.get<std::string>()) : std::nullopt;
    if (!law) refuse("contact.law", name.dump(), "one of " + law_names());
    p.law = *law;
  }
  const LawInfo& info = law_info(p.law);
  for (const auto& item : contact.items()) {
    if (item.key() == "law") continue;
    const ContactParameter* rule = nullptr;
    for (const ContactParameter* candidate : info.parameters) {
      if (item.key() == candidate->scene_key) rule = candidate;
    }
    if (rule == nullptr) {
      std::string keys = "law";
      for (const ContactParameter* candidate : info.parameters) keys += std::string(", ") + candidate->scene_key;
      std::string owner;
      for (const LawInfo& other : all_laws()) {
        for (const ContactParameter* candidate : other.parameters) {
          if (item.key() == candidate->scene_key) owner = std::string(other.name);
        }
      }
      throw std::invalid_argument("scene: unknown key contact." + item.key() +
                                  (owner.empty() ? "" : " (a parameter of the " + owner + " law)") + " for the " +
                                  std::string(info.name) + " law: allowed keys " + keys);
    }
    if (!item.value().is_number()) refuse("contact." + item.key(), item.value().dump(), "a number");
    p.*(rule->member) = item.value().get<double>();
  }
  if (const auto error = validate_contact(p, true)) refuse(error->field, error->value, error->allowed);
  return p;
}

void append_row(std::string& out, const char* format, auto... values) {
  char buf[512];
  const int n = std::snprintf(buf, sizeof buf, format, values...);
  out.append(buf, static_cast<std::size_t>(n));
}

}  // namespace

ParsedScene parse_scene(const json& scene, int threads) {
  if (!scene.is_object()) refuse("scene", "not an object", "a JSON object");
  refuse_unknown_keys(scene, "", {"dimension", "contact", "gravity", "dt_fraction", "max_overlap_fraction",
                                  "duration", "output_interval", "floor", "removal_radius", "removal_depth", "grains"});
  ParsedScene out;
  WorldConfig& config = out.scene.config;
  const double dimension = number(scene, "dimension", "", 3, 2, 3);
  if (dimension != 2 && dimension != 3) refuse("dimension", json(dimension).dump(), "2 or 3");
  config.dimension = static_cast<int>(dimension);
  config.skin = WorldConfig::default_skin(config.dimension);
  config.law = derive_contact_law(contact_parameters(scene.value("contact", json::object())));
  const double t_col = collision_time(config.law);
  out.scene.collision_time = t_col;
  config.gravity = number(scene, "gravity", "", 1.0, 0.0, 1e6);
  // SPEC §3: a step coarser than t_col/10 is refused.
  const double dt_fraction = number(scene, "dt_fraction", "", 20.0, 10.0, 1e7);
  config.dt = t_col / dt_fraction;
  config.max_overlap_fraction = number(scene, "max_overlap_fraction", "", 0.25, 1e-6, 1.0);
  // Grains whose centre is below z = 0 farther than this from the z axis are removed, as a
  // job removes grains that left its disk; without it grains that fall off the floor are
  // kept and followed for ever.
  if (scene.contains("removal_radius")) config.removal_radius = number(scene, "removal_radius", "", 0.0, 0.0, 1e7);
  // And grains under the floor (below z = -removal_depth) wherever they are.
  if (scene.contains("removal_depth")) config.removal_depth = number(scene, "removal_depth", "", 0.0, 0.0, 1e7);
  out.scene.duration = number(scene, "duration", "", 1.0, 0.0, 1e7);
  out.scene.output_interval = number(scene, "output_interval", "", 0.01, 1e-9, 1e7);
  const json floor = scene.value("floor", json::object());
  refuse_unknown_keys(floor, "floor", {"amplitude", "frequency", "ramp"});
  config.floor.amplitude = number(floor, "amplitude", "floor", 0.0, 0.0, 1e3);
  config.floor.angular_frequency = 2.0 * std::numbers::pi * number(floor, "frequency", "floor", 0.0, 0.0, 1e6);
  config.floor.ramp_start = 0.0;
  config.floor.ramp_duration = number(floor, "ramp", "floor", 0.0, 0.0, 1e7);
  config.floor.phase_origin = 0.0;

  if (!scene.contains("grains") || !scene.at("grains").is_array() || scene.at("grains").empty()) {
    refuse("grains", scene.contains("grains") ? scene.at("grains").dump().substr(0, 60) : "missing",
           "a non-empty array of grains");
  }
  out.world = std::make_unique<World>(config, threads);
  const json& grains = scene.at("grains");
  for (std::size_t k = 0; k < grains.size(); ++k) {
    const std::string path = "grains[" + std::to_string(k) + "]";
    const json& g = grains[k];
    if (!g.is_object()) refuse(path, g.dump(), "an object");
    refuse_unknown_keys(g, path, {"x", "v", "w", "d", "floor"});
    const Vec3 x = vector3(g, "x", path, true);
    const Vec3 v = vector3(g, "v", path, false);
    const Vec3 w = vector3(g, "w", path, false);
    const double d = number(g, "d", path, 1.0, 1e-3, 1e6);
    bool is_floor = false;
    if (g.contains("floor")) {
      if (!g.at("floor").is_boolean()) refuse(path + ".floor", g.at("floor").dump(), "true or false");
      is_floor = g.at("floor").get<bool>();
    }
    out.world->add_grain(x, v, w, d, is_floor ? GrainKind::floor : GrainKind::free);
  }
  return out;
}

SceneOutput run_scene(const json& scene_json, int threads) {
  ParsedScene parsed = parse_scene(scene_json, threads);
  World& world = *parsed.world;
  const Scene& scene = parsed.scene;
  SceneOutput out;
  out.grains = world.grains().size();
  out.trajectory_csv = "t,id,x,y,z,vx,vy,vz,wx,wy,wz\n";
  out.energy_csv = "t,kinetic,rotational,potential,elastic,contacts\n";
  std::vector<std::size_t> index_of(world.grains().size());
  auto sample = [&](double t) {
    const Grains& g = world.grains();
    for (std::size_t i = 0; i < g.size(); ++i) index_of[g.id[i]] = i;
    for (std::size_t k = 0; k < g.size(); ++k) {
      const std::size_t i = index_of[k];
      const Vec3 &x = g.position[i], &v = g.velocity[i], &w = g.spin[i];
      append_row(out.trajectory_csv, "%.9g,%zu,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g\n", t, k,
                 x.x, x.y, x.z, v.x, v.y, v.z, w.x, w.y, w.z);
    }
    const Energies e = world.energies();
    append_row(out.energy_csv, "%.9g,%.17g,%.17g,%.17g,%.17g,%zu\n", t, e.kinetic, e.rotational, e.potential,
               e.elastic, e.contacts);
  };
  world.prepare();
  // Samples at whole multiples of the interval, each at the first step at or after it.
  for (std::uint64_t k = 0;; ++k) {
    const double target = static_cast<double>(k) * scene.output_interval;
    if (target > scene.duration * (1.0 + 1e-12)) break;
    world.advance_to(target - 0.5 * world.config().dt);
    sample(world.time());
  }
  out.steps = world.steps();
  out.simulated = world.time();
  out.state_hash = world.state_hash();
  return out;
}

}  // namespace pileflow::dem
