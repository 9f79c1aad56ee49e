// What an operator chooses when planning an inspection (the web UI's plan page, `POST
// /api/runs`): entry and exit openings, the creep distances, the speed and a noise preset. The
// plan is applied to the world's YAML text, so the run folder's world.yaml is exactly what ran
// and a replay of its recording needs nothing else.
#pragma once

#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "world/world.h"

namespace pipeslam {

// A plan that cannot be run; what() is "<field>: <what is wrong>".
struct PlanError : std::invalid_argument {
  using std::invalid_argument::invalid_argument;
};

struct MissionPlan {
  std::optional<std::string> entry, exit;  // opening ids; both or neither
  std::optional<double> d_max_cap_m, d_min_m, mover_speed_m_s;
  std::string noise = "default";           // default (the world's) | datasheet | paper | stress | no-gps
};

const std::vector<std::string>& NoisePresets();

// Node ids from entry to exit along the pipes, shortest by centreline length.
std::vector<std::string> PlanRoute(const World& world, const std::string& entry, const std::string& exit);

// The world file with the plan applied (a route "planned" from entry to exit, the mission
// settings, the noise preset). Throws PlanError.
std::string ApplyPlan(const std::string& world_yaml, const World& world, const MissionPlan& plan);

// Route length and the expected mission duration for a planned world.
nlohmann::json PlanSummary(const World& planned);

// The network as the browser draws it: nodes (id, type, position), pipes, routes.
nlohmann::json NetworkJson(const World& world);

}  // namespace pipeslam
