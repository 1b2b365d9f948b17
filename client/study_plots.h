#pragma once
// Plots of the study table (`pileflow plot --table --mu ...`, `pileflow report`): a value
// of each group against one of its --by fields, with both of its errors as error bars.
#include <string>

#include <nlohmann/json.hpp>

#include "client/plotting.h"

namespace pileflow::client {

// The study table's value names (c, c0, a, v_bar_ref, mu_free); the per-job table's
// ndt_bulk.c, ndt_surface.c0, layer.a and ndt_bulk.mu map to them.
std::string study_value_name(const std::string& value);

// `value` of every row against the row's `field` (numbers on a numeric axis, other text
// as named tics), one series per value of the other --by fields; error bars: the fit's
// standard error (left) and the bootstrap over jobs (right). mu_free also draws the
// table's mu (with its error band) where it has one. Writes out/table_VALUE_by_FIELD.png
// and returns it; throws when no row has the value.
fs::path plot_study_value(const nlohmann::json& table, const std::string& value, const std::string& field,
                          const fs::path& out);

}  // namespace pileflow::client
