#include "mission_plan.h"

#include <yaml-cpp/yaml.h>

#include <cmath>
#include <regex>
#include <sstream>
#include <limits>
#include <queue>

#include "geometry/route_path.h"
#include "sensors/noise_presets.h"
#include "world/world_loader.h"

namespace pipeslam {

namespace {

// Both robots drive the whole route in turns, so a mission takes about 2 L / v; stops,
// acceleration and pan-head waits add this share, as a kunming mission's own duration gave it
// (the README's planning figures).
constexpr double kCreepOverhead = 1.12;

}  // namespace

const std::vector<std::string>& NoisePresets() {
  // "default": the world's own noise; the named presets of sensors/noise_presets.h; "no-gps":
  // the world's noise with no fix heard at any opening (a fault case).
  static const std::vector<std::string> presets = [] {
    std::vector<std::string> p = {"default"};
    for (const std::string& n : NoisePresetNames()) p.push_back(n);
    p.push_back("no-gps");
    return p;
  }();
  return presets;
}

std::vector<std::string> PlanRoute(const World& world, const std::string& entry, const std::string& exit) {
  const PipeNetwork& net = world.network;
  auto index = [&](const std::string& id, const char* field) {
    const auto it = net.node_index.find(id);
    if (it == net.node_index.end()) throw PlanError(std::string(field) + ": no node '" + id + "' in " + world.name);
    if (net.nodes[it->second].type != NodeType::kOpening) {
      throw PlanError(std::string(field) + ": '" + id + "' is a " + NodeTypeName(net.nodes[it->second].type) +
                      ", not an opening");
    }
    return it->second;
  };
  if (world.kind != World::Kind::kPipes) throw PlanError("entry: " + world.name + " is a room; it has no openings");
  const int from = index(entry, "entry"), to = index(exit, "exit");
  if (from == to) throw PlanError("exit: must differ from the entry");
  std::vector<std::vector<int>> adjacent(net.nodes.size());
  for (const NetworkPipe& p : net.pipes) {
    adjacent[p.from].push_back(p.to);
    adjacent[p.to].push_back(p.from);
  }
  std::vector<double> dist(net.nodes.size(), std::numeric_limits<double>::infinity());
  std::vector<int> previous(net.nodes.size(), -1);
  using Item = std::pair<double, int>;
  std::priority_queue<Item, std::vector<Item>, std::greater<>> queue;
  dist[from] = 0.0;
  queue.push({0.0, from});
  while (!queue.empty()) {
    const auto [d, n] = queue.top();
    queue.pop();
    if (d > dist[n]) continue;
    // A route passes through openings only at its ends.
    if (n != from && net.nodes[n].type == NodeType::kOpening) continue;
    for (int m : adjacent[n]) {
      const double nd = d + (net.nodes[m].world_p - net.nodes[n].world_p).norm();
      if (nd < dist[m]) {
        dist[m] = nd;
        previous[m] = n;
        queue.push({nd, m});
      }
    }
  }
  if (previous[to] < 0) throw PlanError("exit: no pipe path from " + entry + " to " + exit);
  std::vector<std::string> via;
  for (int n = to; n >= 0; n = previous[n]) via.insert(via.begin(), net.nodes[n].id);
  return via;
}

std::string ApplyPlan(const std::string& world_yaml, const World& world, const MissionPlan& plan) {
  YAML::Node root = YAML::Load(world_yaml);
  if (plan.entry.has_value() != plan.exit.has_value()) {
    throw PlanError(plan.entry ? "exit: required with an entry" : "entry: required with an exit");
  }
  YAML::Node mission = root["mission"] ? root["mission"] : YAML::Node(YAML::NodeType::Map);
  if (plan.entry) {
    const std::vector<std::string> via = PlanRoute(world, *plan.entry, *plan.exit);
    YAML::Node route;
    route["name"] = "planned";
    for (const auto& id : via) route["via"].push_back(id);
    YAML::Node routes = root["routes"];
    YAML::Node kept(YAML::NodeType::Sequence);
    for (const auto& r : routes) {
      if (!(r["name"] && r["name"].as<std::string>() == "planned")) kept.push_back(r);
    }
    kept.push_back(route);
    root["routes"] = kept;
    mission["route"] = "planned";
  }
  // Messages name the request's own fields (d_max_m, speed_m_s), not the world file's keys.
  auto set = [&](const char* key, const char* field, const std::optional<double>& v, double lo, double hi) {
    if (!v) return;
    if (!std::isfinite(*v) || *v < lo || *v > hi) {
      std::ostringstream m;
      m << field << ": " << *v << " is outside " << lo << " to " << hi;
      throw PlanError(m.str());
    }
    mission[key] = *v;
  };
  set("d_max_cap_m", "d_max_m", plan.d_max_cap_m, 0.8, 5.0);
  set("d_min_m", "d_min_m", plan.d_min_m, 0.3, 3.0);
  set("mover_speed_m_s", "speed_m_s", plan.mover_speed_m_s, 0.05, 1.0);
  // The loader's rule on the two, in the request's words (it read "plan:17: mission:
  // d_max_cap_m must exceed d_min_m by at least 0.2 m").
  if (plan.d_max_cap_m || plan.d_min_m) {
    const MissionSettings defaults;
    const double d_max = mission["d_max_cap_m"] ? mission["d_max_cap_m"].as<double>() : defaults.d_max_cap_m;
    const double d_min = mission["d_min_m"] ? mission["d_min_m"].as<double>() : defaults.d_min_m;
    if (d_max <= d_min + 0.2) {
      std::ostringstream m;
      m << "d_max_m: " << d_max << " m must exceed d_min_m (" << d_min << " m) by at least 0.2 m";
      throw PlanError(m.str());
    }
  }
  root["mission"] = mission;
  const auto& presets = NoisePresets();
  if (std::find(presets.begin(), presets.end(), plan.noise) == presets.end()) {
    std::string names;
    for (const std::string& n : presets) names += (names.empty() ? "" : ", ") + n;
    throw PlanError("noise: '" + plan.noise + "' is not a preset (" + names + ")");
  }
  if (plan.noise == "no-gps") {
    YAML::Node sensors = root["sensors"] ? root["sensors"] : YAML::Node(YAML::NodeType::Map);
    sensors["gps"]["reception_radius_m"] = 0.0;
    root["sensors"] = sensors;
  } else if (plan.noise != "default") {
    // The preset replaces the world's; single figures the world file overrides stay overridden.
    root["noise"] = plan.noise;
  }
  YAML::Emitter out;
  out << root;
  std::string text = std::string(out.c_str()) + "\n";
  // The planned world must load: the loader's checks (route along pipes, d_max above d_min...)
  // speak for the plan.
  try {
    LoadWorldText(text, "plan");
  } catch (const std::exception& e) {
    // The loader names a line of the generated world file ("plan:17: ..."): drop it, the
    // operator never saw that file.
    std::string what = e.what();
    static const std::regex line("^plan:[0-9]+: ");
    what = std::regex_replace(what, line, "", std::regex_constants::format_first_only);
    throw PlanError("the planned mission cannot run: " + what);
  }
  return text;
}

nlohmann::json PlanSummary(const World& planned) {
  const RoutePath path = RoutePath::FromWorld(planned);
  const double length = path.Length();
  const double speed = planned.mission.mover_speed_m_s;
  nlohmann::json route = nlohmann::json::array();
  const Route& r = planned.MissionRoute();
  for (int n : r.via_nodes) route.push_back(planned.network.nodes[n].id);
  return {{"route", r.name}, {"via", route}, {"length_m", length},
          {"expected_mission_s", kCreepOverhead * 2.0 * length / speed},
          {"expected_baseline_s", length / speed}};
}

nlohmann::json NetworkJson(const World& world) {
  nlohmann::json nodes = nlohmann::json::array(), pipes = nlohmann::json::array(),
                 routes = nlohmann::json::array();
  for (const NetworkNode& n : world.network.nodes) {
    nodes.push_back({{"id", n.id}, {"type", NodeTypeName(n.type)},
                     {"at", {n.world_p.x(), n.world_p.y(), n.world_p.z()}}});
  }
  for (const NetworkPipe& p : world.network.pipes) {
    pipes.push_back({{"from", world.network.nodes[p.from].id}, {"to", world.network.nodes[p.to].id},
                     {"inner_diameter_m", p.inner_diameter_m}});
  }
  for (const Route& r : world.routes) {
    nlohmann::json via = nlohmann::json::array();
    for (int n : r.via_nodes) via.push_back(world.network.nodes[n].id);
    nlohmann::json waypoints = nlohmann::json::array();
    for (const auto& w : r.waypoints) waypoints.push_back({w.x(), w.y(), w.z()});
    routes.push_back({{"name", r.name}, {"via", via}, {"waypoints", waypoints}});
  }
  nlohmann::json j = {{"kind", world.kind == World::Kind::kRoom ? "room" : "pipes"},
                      {"nodes", nodes}, {"pipes", pipes}, {"routes", routes}};
  if (world.kind == World::Kind::kRoom) {
    j["room_size_m"] = {world.room.size_m.x(), world.room.size_m.y(), world.room.size_m.z()};
  }
  return j;
}

}  // namespace pipeslam
