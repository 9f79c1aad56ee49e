#include <chrono>
#include <cstdio>
#include <iostream>
#include <nlohmann/json.hpp>

#include "cli_args.h"
#include "commands.h"
#include "run_scene_loader.h"
#include "views.h"

namespace pipeslam {

namespace {

std::pair<int, int> ParseSize(const CliArgs& cli, const std::string& text) {
  int w = 0, h = 0;
  char x = 0, extra = 0;
  if (std::sscanf(text.c_str(), "%d%c%d%c", &w, &x, &h, &extra) != 3 || (x != 'x' && x != 'X') ||
      w < 16 || h < 16 || w > 8192 || h > 8192) {
    cli.Fail("--size '" + text + "': expected WxH with 16..8192 pixels each, e.g. 1280x720");
  }
  return {w, h};
}

}  // namespace

int SnapshotCommand(const std::vector<std::string>& args) {
  const CliArgs cli("snapshot", args, {"view", "chainage", "size", "out", "color"}, {"json"});
  if (cli.Positional().size() != 1) cli.Fail("expected one run folder: pipeslam snapshot RUN_DIR --view V --out FILE.png");
  const auto out = cli.Value("out");
  if (!out) cli.Fail("--out FILE.png is required");
  const auto kind = ParseViewKind(cli.Value("view", "overview"));
  if (!kind) cli.Fail("--view '" + cli.Value("view", "") + "': expected overview, interior, map, ape-plot or unrolled");
  ViewOptions options;
  options.kind = *kind;
  std::tie(options.width_px, options.height_px) = ParseSize(cli, cli.Value("size", "1280x720"));
  options.chainage_m = cli.DoubleValue("chainage", 0.0);
  const std::string color = cli.Value("color", "auto");
  if (color == "height") options.coloring = MapColoring::kHeight;
  else if (color == "error") options.coloring = MapColoring::kSurfaceDistance;
  else if (color == "pipe") options.coloring = MapColoring::kPipeDeviation;
  else if (color != "auto") cli.Fail("--color '" + color + "': expected auto, height, error or pipe");

  const auto t0 = std::chrono::steady_clock::now();
  SceneRequest request;
  request.map = options.kind == ViewKind::kMap || options.kind == ViewKind::kInterior || options.kind == ViewKind::kUnrolled;
  request.mesh = options.kind == ViewKind::kInterior;
  request.surface_distance = request.map && options.coloring != MapColoring::kHeight;
  const RunScene scene = LoadRunScene(cli.Positional()[0], request);
  const auto t1 = std::chrono::steady_clock::now();
  const Image image = RenderView(scene, options);
  const auto t2 = std::chrono::steady_clock::now();
  WritePng(image, *out);
  const double load_s = std::chrono::duration<double>(t1 - t0).count();
  const double render_s = std::chrono::duration<double>(t2 - t1).count();
  if (cli.Flag("json")) {
    std::cout << nlohmann::json({{"file", *out}, {"view", ViewKindName(*kind)}, {"width", image.width},
                                 {"height", image.height}, {"load_s", load_s}, {"render_s", render_s}})
                     .dump(2)
              << "\n";
  } else {
    std::printf("%s: %s view %dx%d (run folder read in %.2f s, rendered in %.2f s)\n", out->c_str(),
                ViewKindName(*kind), image.width, image.height, load_s, render_s);
  }
  return 0;
}

}  // namespace pipeslam
