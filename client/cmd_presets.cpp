// pileflow presets [NAME]: the presets, or every field of one with its value and unit.
#include <cstdio>
#include <iostream>
#include <memory>

#include "client/cmd_common.h"
#include "client/command.h"
#include "client/spec_fields.h"
#include "core/job/spec.h"

namespace pileflow::client {
namespace {

struct PresetsOptions {
  std::string name;
  bool json = false;
};

void register_presets(CLI::App& app, int& exit_code) {
  auto options = std::make_shared<PresetsOptions>();
  auto* command = app.add_subcommand(
      "presets", "list the presets, or every field of one (NAME) with its value, unit and meaning: the --set keys");
  command->add_option("name", options->name, preset_help());
  command->add_flag("--json", options->json, "print JSON");
  command->callback([options, &exit_code] {
    run_guarded(
        exit_code,
        [&] {
          if (options->name.empty()) {
            nlohmann::json out = nlohmann::json::array();
            if (!options->json) std::printf("%-10s %-9s %-16s %-10s %s\n", "preset", "dimension", "disk radius",
                                            "duration", "differs from paper-2d");
            for (const auto& name : job::preset_names()) {
              const auto spec = job::preset(name);
              out.push_back({{"name", name}, {"dimension", spec.dimension()},
                             {"disk_radius_mm", spec.disk_radius_mm()}, {"duration_s", spec.duration_s()}});
              if (!options->json) {
                std::printf("%-10s %-9u %-16s %-10s %s\n", name.c_str(), spec.dimension(),
                            (job::format_number(spec.disk_radius_mm()) + " mm").c_str(),
                            (job::format_number(spec.duration_s()) + " s").c_str(),
                            name == "paper-2d" ? "-" : [&] {
                              proto::JobSpec relabelled = spec;
                              relabelled.set_preset("paper-2d");
                              return differences_text(relabelled);
                            }().c_str());
              }
            }
            if (options->json) std::cout << out.dump() << "\n";
            else std::printf("`pileflow presets NAME` lists every field of one; --set key=value overrides a field.\n");
            return kExitOk;
          }
          const auto spec = job::preset(options->name);
          nlohmann::json out = nlohmann::json::array();
          if (!options->json) std::printf("%-21s %-12s %-9s %s\n", "field (--set key)", "value", "unit", "meaning");
          for (const auto& info : spec_field_infos()) {
            const std::string value = spec_value_text(spec, info.name);
            out.push_back({{"field", info.name}, {"value", value}, {"unit", info.unit}, {"meaning", info.meaning}});
            if (!options->json) {
              std::printf("%-21s %-12s %-9s %s\n", info.name.c_str(), value.empty() ? "(empty)" : value.c_str(),
                          info.unit.empty() ? "-" : info.unit.c_str(), info.meaning.c_str());
            }
          }
          if (options->json) std::cout << nlohmann::json{{"preset", options->name}, {"fields", out}}.dump() << "\n";
          return kExitOk;
        },
        "presets");
  });
}

const RegisterCommand presets_command(register_presets);

}  // namespace
}  // namespace pileflow::client
