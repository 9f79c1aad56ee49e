#include <chrono>
#include <cstdio>
#include <iostream>
#include <map>
#include <nlohmann/json.hpp>

#include "cad/cad_mesh.h"
#include "cad/network_extraction.h"
#include "cli_args.h"
#include "commands.h"
#include "core/atomic_file.h"

namespace pipeslam {

namespace {

nlohmann::json NetworkSummary(const ExtractedNetwork& net) {
  std::map<std::string, int> types;
  for (const auto& n : net.nodes) ++types[n.type];
  nlohmann::json pipes = nlohmann::json::array();
  double min_inner = 1e9;
  for (const auto& p : net.pipes) {
    pipes.push_back({{"from", p.from}, {"to", p.to}, {"inner_diameter_m", p.inner_diameter_m},
                     {"min_clear_m", p.min_inner_m}, {"width_m", p.width_m}, {"height_m", p.height_m}});
    min_inner = std::min(min_inner, p.min_inner_m);
  }
  nlohmann::json nodes = nlohmann::json::array();
  for (const auto& n : net.nodes) {
    nodes.push_back({{"type", n.type}, {"at", {n.world_p.x(), n.world_p.y(), n.world_p.z()}}, {"bend_radius_m", n.bend_radius_m}});
  }
  return {{"openings", types["opening"]}, {"junctions", {{"tee", types["tee"]}, {"four-way", types["four-way"]}}},
          {"bends", types["bend"]}, {"centreline_length_m", net.centreline_length_m},
          {"bore_diameter_m", net.bore_diameter_m}, {"min_clear_m", min_inner}, {"cell_m", net.cell_m},
          {"bore_cells", net.bore_cells}, {"skeleton_cells", net.skeleton_cells}, {"nodes", nodes}, {"pipes", pipes}};
}

}  // namespace

int ImportCommand(const std::vector<std::string>& args) {
  const CliArgs cli("import", args, {"unit", "up"}, {"json"});
  if (cli.Positional().size() != 1) cli.Fail("expected one CAD file: pipeslam import FILE [--unit U] [--up z|y] [--json]");
  CadImportOptions options;
  if (const auto unit = cli.Value("unit")) {
    options.metres_per_unit = ParseUnit(*unit);
    if (!options.metres_per_unit) cli.Fail("--unit '" + *unit + "': expected m, mm, cm, inch or ft");
  }
  if (const auto up = cli.Value("up")) {
    if (*up == "z") options.up = UpAxis::kZ;
    else if (*up == "y") options.up = UpAxis::kY;
    else cli.Fail("--up '" + *up + "': expected z or y");
  }
  const auto t0 = std::chrono::steady_clock::now();
  const std::string file = cli.Positional()[0];
  const CadMesh cad = LoadCadMesh(file, options);
  const auto t1 = std::chrono::steady_clock::now();
  ExtractedNetwork net;
  try {
    net = ExtractPipeNetwork(cad.mesh);
  } catch (const std::runtime_error& e) {
    throw std::runtime_error(file + ": " + e.what());
  }
  const auto t2 = std::chrono::steady_clock::now();
  nlohmann::json summary = NetworkSummary(net);
  summary["file"] = file;
  summary["triangles"] = cad.mesh.triangles.size();
  summary["area_m2"] = cad.area_m2;
  summary["metres_per_unit"] = cad.metres_per_unit;
  summary["unit_from"] = cad.unit_source;
  summary["up"] = cad.up == UpAxis::kZ ? "z" : "y";
  summary["up_from"] = cad.up_source;
  summary["read_s"] = std::chrono::duration<double>(t1 - t0).count();
  summary["extract_s"] = std::chrono::duration<double>(t2 - t1).count();
  if (cli.Flag("json")) {
    std::cout << summary.dump(2) << "\n";
  } else {
    std::printf("%s: %zu triangles, %.3g m per unit (%s), %s up (%s)\n", file.c_str(), cad.mesh.triangles.size(),
                cad.metres_per_unit, cad.unit_source.c_str(), cad.up == UpAxis::kZ ? "z" : "y", cad.up_source.c_str());
    std::printf("network: %d openings, %d tees, %d four-ways, %d bends; centreline %.3f m; bore %.3f m\n",
                summary["openings"].get<int>(), summary["junctions"]["tee"].get<int>(),
                summary["junctions"]["four-way"].get<int>(), summary["bends"].get<int>(),
                net.centreline_length_m, net.bore_diameter_m);
    for (const auto& p : net.pipes) {
      std::printf("  pipe %d-%d: inner %.3f m (profile %.3f x %.3f m, clear %.3f m)\n", p.from, p.to,
                  p.inner_diameter_m, p.width_m, p.height_m, p.min_inner_m);
    }
    std::printf("read in %.2f s, extracted in %.2f s\n", summary["read_s"].get<double>(), summary["extract_s"].get<double>());
  }
  return 0;
}

}  // namespace pipeslam
