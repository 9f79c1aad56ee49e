#include "world_info.h"

#include <fstream>
#include <sstream>
#include <stdexcept>

#include "geometry/network_summary.h"
#include "geometry/route_path.h"

namespace pipeslam {

nlohmann::json WorldSummaryJson(const World& world) {
  nlohmann::json j;
  j["name"] = world.name;
  j["description"] = world.description;
  j["kind"] = world.kind == World::Kind::kPipes ? "pipes" : "room";
  j["mission_route"] = world.MissionRoute().name;
  j["mission_route_length_m"] = RoutePath::FromWorld(world).Length();
  nlohmann::json routes = nlohmann::json::array();
  for (const auto& r : world.routes) routes.push_back(r.name);
  j["routes"] = routes;
  if (world.kind == World::Kind::kPipes) {
    const NetworkSummary s = SummarizeNetwork(world.network);
    j["length_m"] = s.total_length_m;
    j["longest_straight_m"] = s.longest_straight_m;
    j["junctions"] = {{"tee", s.tees}, {"four-way", s.four_ways}};
    j["bends"] = s.bends;
    j["bend_angles_deg"] = s.bend_angles_deg;
    j["openings"] = s.openings;
    j["inner_diameter_m"] = s.inner_diameter_max_m;
    nlohmann::json openings = nlohmann::json::array();
    for (const auto& n : world.network.nodes) {
      if (n.type == NodeType::kOpening) openings.push_back(n.id);
    }
    j["opening_ids"] = openings;
  } else {
    j["room_size_m"] = {world.room.size_m.x(), world.room.size_m.y(), world.room.size_m.z()};
    j["objects"] = world.room.objects.size();
  }
  return j;
}

std::string ReadWorldText(const World& world) {
  std::ifstream in(world.source_path);
  if (!in) throw std::runtime_error(world.source_path + ": cannot read world file");
  std::stringstream buffer;
  buffer << in.rdbuf();
  return buffer.str();
}

}  // namespace pipeslam
