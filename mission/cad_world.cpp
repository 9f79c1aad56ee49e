#include "cad_world.h"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <map>
#include <sstream>

#include "cad/network_extraction.h"
#include "mission_plan.h"
#include "world/world_loader.h"

namespace pipeslam {

namespace {

nlohmann::json NetworkSummary(const ExtractedNetwork& net) {
  std::map<std::string, int> types;
  for (const auto& n : net.nodes) ++types[n.type];
  nlohmann::json pipes = nlohmann::json::array();
  double min_inner = 1e9;
  for (const auto& p : net.pipes) {
    pipes.push_back({{"from", p.from}, {"to", p.to}, {"inner_diameter_m", p.inner_diameter_m},
                     {"min_clear_m", p.min_inner_m}, {"width_m", p.width_m}, {"height_m", p.height_m},
                     {"floor_below_axis_m", p.floor_below_axis_m}, {"profile", p.circular ? "round" : "non-circular"}});
    min_inner = std::min(min_inner, p.min_inner_m);
  }
  nlohmann::json nodes = nlohmann::json::array();
  for (const auto& n : net.nodes) {
    nodes.push_back({{"type", n.type}, {"at", {n.world_p.x(), n.world_p.y(), n.world_p.z()}}, {"bend_radius_m", n.bend_radius_m}});
  }
  return {{"openings", types["opening"]}, {"junctions", {{"tee", types["tee"]}, {"four-way", types["four-way"]}}},
          {"bends", types["bend"]}, {"centreline_length_m", net.centreline_length_m},
          {"bore_diameter_m", net.bore_diameter_m}, {"min_clear_m", min_inner}, {"cell_m", net.cell_m},
          {"bore_cells", net.bore_cells}, {"skeleton_cells", net.skeleton_cells}, {"two_sided_triangles", net.two_sided_triangles}, {"nodes", nodes}, {"pipes", pipes}};
}

}  // namespace

// The robots (150 mm bodies on 70 mm wheels, the pan head and the LiDAR above) need this much.
constexpr double kRobotClearM = 0.25;

// The world file of an extracted network: nodes, pipes, the route between the two openings
// farthest apart along the pipes, and the mesh the simulator ray casts against.
std::string WorldYaml(const ExtractedNetwork& net, const CadMesh& cad, const std::filesystem::path& file,
                      const std::string& name, const std::filesystem::path& mesh_ref) {
  std::map<std::string, int> counters;
  std::vector<std::string> ids;
  for (const auto& n : net.nodes) {
    const std::string prefix = n.type == "opening" ? "O" : n.type == "bend" ? "B" : n.type == "tee" ? "T"
                             : n.type == "four-way" ? "X" : "";
    if (prefix.empty()) {
      throw std::runtime_error(file.string() + ": a junction of " + n.type.substr(9) +
                               " pipes; worlds have tees (3) and four-ways (4) only");
    }
    ids.push_back(prefix + std::to_string(++counters[prefix]));
  }
  // Round pipes: the median inner diameter. A network of other profiles (a vault, an egg): its
  // width (what bends and the robots' side clearance see) and the floor's depth.
  std::vector<double> diameters, widths, floors;
  for (const auto& p : net.pipes) {
    diameters.push_back(p.inner_diameter_m);
    if (!p.circular) widths.push_back(p.width_m), floors.push_back(p.floor_below_axis_m);
  }
  auto median = [](std::vector<double> v) {
    std::sort(v.begin(), v.end());
    return v[v.size() / 2];
  };
  const bool round = widths.size() * 2 <= net.pipes.size();
  const double diameter = round ? median(diameters) : median(widths);
  std::ostringstream y;
  y.precision(6);
  y << std::fixed;
  y << "format: pipeslam-world/1\nname: " << name << "\n";
  y << "description: >-\n  Imported by pipeslam import from " << file.filename().string() << " ("
    << cad.mesh.triangles.size() << " triangles); network extracted from the geometry.\n";
  y << "kind: pipes\n";
  if (round) {
    y << "inner_diameter_m: " << diameter << "\n";
  } else {
    std::vector<double> heights;
    for (const auto& p : net.pipes) heights.push_back(p.height_m);
    y << "# Not round: profile " << diameter << " m wide x " << median(heights) << " m high; inner_diameter_m is\n"
      << "# its width, and the floor lies floor_below_axis_m below the centreline.\n";
    y << "inner_diameter_m: " << diameter << "\nfloor_below_axis_m: " << median(floors) << "\n";
  }
  y << "mesh: {file: \"" << mesh_ref.string() << "\", metres_per_unit: " << cad.metres_per_unit
    << ", up: " << (cad.up == UpAxis::kZ ? "z" : "y") << "}\n";
  y << "nodes:\n";
  for (std::size_t i = 0; i < net.nodes.size(); ++i) {
    const auto& n = net.nodes[i];
    y << "  - {id: " << ids[i] << ", type: " << n.type << ", at: [" << n.world_p.x() << ", " << n.world_p.y() << ", "
      << n.world_p.z() << "]";
    if (n.type == "bend") y << ", radius_m: " << n.bend_radius_m;
    y << "}\n";
  }
  y << "pipes:\n";
  for (const auto& p : net.pipes) y << "  - [" << ids[static_cast<std::size_t>(p.from)] << ", " << ids[static_cast<std::size_t>(p.to)] << "]\n";
  // The main route: between the two openings farthest apart along the pipes.
  World skeleton;
  skeleton.name = name;
  for (std::size_t i = 0; i < net.nodes.size(); ++i) {
    NetworkNode node;
    node.id = ids[i];
    node.type = net.nodes[i].type == "opening" ? NodeType::kOpening : net.nodes[i].type == "bend" ? NodeType::kBend
              : net.nodes[i].type == "tee" ? NodeType::kTee : NodeType::kFourWay;
    node.world_p = net.nodes[i].world_p;
    skeleton.network.node_index[node.id] = static_cast<int>(i);
    skeleton.network.nodes.push_back(node);
  }
  for (const auto& p : net.pipes) skeleton.network.pipes.push_back({p.from, p.to, p.inner_diameter_m, 0});
  skeleton.network.IndexPipes();
  std::vector<std::string> openings;
  for (std::size_t i = 0; i < ids.size(); ++i) if (net.nodes[i].type == "opening") openings.push_back(ids[i]);
  if (openings.size() < 2) throw std::runtime_error(file.string() + ": fewer than two openings; no route to drive");
  std::vector<std::string> best;
  double best_length = -1.0;
  for (std::size_t a = 0; a < openings.size(); ++a) {
    for (std::size_t b = a + 1; b < openings.size(); ++b) {
      std::vector<std::string> via;
      try {
        via = PlanRoute(skeleton, openings[a], openings[b]);
      } catch (const PlanError&) {
        continue;
      }
      double length = 0.0;
      for (std::size_t k = 1; k < via.size(); ++k) {
        length += (skeleton.network.nodes[skeleton.network.node_index.at(via[k])].world_p -
                   skeleton.network.nodes[skeleton.network.node_index.at(via[k - 1])].world_p).norm();
      }
      if (length > best_length) best_length = length, best = via;
    }
  }
  if (best.empty()) throw std::runtime_error(file.string() + ": no two openings are joined by pipes");
  y << "routes:\n  - {name: main, via: [";
  for (std::size_t k = 0; k < best.size(); ++k) y << (k ? ", " : "") << best[k];
  y << "]}\nmission: {route: main}\n";
  return y.str();
}

CadWorldImport ImportCadWorld(const std::filesystem::path& path, const CadImportOptions& options,
                              const std::optional<WorldTarget>& target) {
  const std::string file = path.string();
  const auto t0 = std::chrono::steady_clock::now();
  const CadMesh cad = LoadUntrustedCadMesh(path, options);
  const auto t1 = std::chrono::steady_clock::now();
  ExtractedNetwork net;
  try {
    net = ExtractPipeNetwork(cad.mesh);
  } catch (const std::runtime_error& e) {
    throw std::runtime_error(file + ": " + e.what());
  }
  const auto t2 = std::chrono::steady_clock::now();
  CadWorldImport result;
  nlohmann::json& summary = result.summary;
  summary = NetworkSummary(net);
  const double narrowest = summary["min_clear_m"].get<double>();
  if (narrowest < kRobotClearM) {
    char what[200];
    std::snprintf(what, sizeof(what), ": the pipe is %.3f m across at its narrowest; the robots need %.2f m "
                  "(150 mm bodies, 70 mm wheels, sensors above)", narrowest, kRobotClearM);
    throw std::runtime_error(file + what);
  }
  if (target) {
    result.yaml = WorldYaml(net, cad, path, target->name, target->mesh_ref);
    // The world must load (bends, fittings, slopes checked) before anything is written.
    try {
      LoadWorldText(result.yaml, target->name + ".yaml");
    } catch (const std::exception& e) {
      throw std::runtime_error(file + ": the extracted network is not a valid world: " + e.what());
    }
  }
  summary["file"] = file;
  summary["triangles"] = cad.mesh.triangles.size();
  summary["area_m2"] = cad.area_m2;
  summary["metres_per_unit"] = cad.metres_per_unit;
  summary["unit_from"] = cad.unit_source;
  summary["up"] = cad.up == UpAxis::kZ ? "z" : "y";
  summary["up_from"] = cad.up_source;
  summary["read_s"] = std::chrono::duration<double>(t1 - t0).count();
  summary["extract_s"] = std::chrono::duration<double>(t2 - t1).count();
  return result;
}

}  // namespace pipeslam
