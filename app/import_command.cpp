#include <cstdio>
#include <filesystem>
#include <iostream>
#include <nlohmann/json.hpp>

#include "cad/cad_mesh.h"
#include "cad_world.h"
#include "cli_args.h"
#include "commands.h"
#include "core/atomic_file.h"

namespace pipeslam {

int ImportCommand(const std::vector<std::string>& args) {
  const CliArgs cli("import", args, {"out", "unit", "up", "name"}, {"json"});
  if (cli.Positional().size() != 1) cli.Fail("expected one CAD file: pipeslam import FILE [--out WORLD.yaml] [--unit U] [--up z|y] [--json]");
  CadImportOptions options;
  if (const auto unit = cli.Value("unit")) {
    options.metres_per_unit = ParseUnit(*unit);
    if (!options.metres_per_unit) cli.Fail("--unit '" + *unit + "': expected m, mm, cm, inch or ft");
  }
  if (const auto up = cli.Value("up")) {
    options.up = ParseUpAxis(*up);
    if (!options.up) cli.Fail("--up '" + *up + "': expected z or y");
  }
  const std::string file = cli.Positional()[0];
  std::optional<WorldTarget> target;
  const auto out = cli.Value("out");
  if (out) {
    const std::filesystem::path out_path = *out;
    target = WorldTarget{cli.Value("name", out_path.stem().string()), std::filesystem::absolute(file)};
  }
  CadWorldImport result = ImportCadWorld(file, options, target);
  nlohmann::json& summary = result.summary;
  if (out) {
    WriteFileAtomically(*out, result.yaml);
    summary["world_file"] = *out;
  }
  if (cli.Flag("json")) {
    std::cout << summary.dump(2) << "\n";
  } else {
    std::printf("%s: %zu triangles, %.3g m per unit (%s), %s up (%s)\n", file.c_str(), summary["triangles"].get<std::size_t>(),
                summary["metres_per_unit"].get<double>(), summary["unit_from"].get<std::string>().c_str(),
                summary["up"].get<std::string>().c_str(), summary["up_from"].get<std::string>().c_str());
    std::printf("network: %d openings, %d tees, %d four-ways, %d bends; centreline %.3f m; bore %.3f m\n",
                summary["openings"].get<int>(), summary["junctions"]["tee"].get<int>(),
                summary["junctions"]["four-way"].get<int>(), summary["bends"].get<int>(),
                summary["centreline_length_m"].get<double>(), summary["bore_diameter_m"].get<double>());
    for (const auto& p : summary["pipes"]) {
      std::printf("  pipe %d-%d: inner %.3f m (%s profile %.3f x %.3f m, floor %.3f m below the axis, clear %.3f m)\n",
                  p["from"].get<int>(), p["to"].get<int>(), p["inner_diameter_m"].get<double>(),
                  p["profile"].get<std::string>().c_str(), p["width_m"].get<double>(), p["height_m"].get<double>(),
                  p["floor_below_axis_m"].get<double>(), p["min_clear_m"].get<double>());
    }
    std::printf("read in %.2f s, extracted in %.2f s\n", summary["read_s"].get<double>(), summary["extract_s"].get<double>());
    if (summary.contains("world_file")) std::printf("world written: %s\n", summary["world_file"].get<std::string>().c_str());
  }
  return 0;
}

}  // namespace pipeslam
