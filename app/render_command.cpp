#include <cstdio>
#include <iostream>

#include "cli_args.h"
#include "commands.h"
#include "run_folder.h"
#include "run_pictures.h"

namespace pipeslam {

int RenderCommand(const std::vector<std::string>& args) {
  const CliArgs cli("render", args, {"size"}, {"no-tiles", "json"});
  if (cli.Positional().size() != 1) cli.Fail("expected one run folder: pipeslam render RUN_DIR");
  RunPicturesSettings settings;
  const std::string size = cli.Value("size", "1280x720");
  char x = 0, extra = 0;
  if (std::sscanf(size.c_str(), "%d%c%d%c", &settings.width_px, &x, &settings.height_px, &extra) != 3 ||
      x != 'x' || settings.width_px < 16 || settings.height_px < 16 || settings.width_px > 8192 ||
      settings.height_px > 8192) {
    cli.Fail("--size '" + size + "': expected WxH with 16..8192 pixels each, e.g. 1280x720");
  }
  settings.tiles = !cli.Flag("no-tiles");
  RunFolder folder(cli.Positional()[0], true);
  const nlohmann::json info = folder.ReadManifest();
  const nlohmann::json result = WriteRunPictures(folder, nullptr, settings);
  folder.WriteManifest(info);
  if (cli.Flag("json")) {
    std::cout << result.dump(2) << "\n";
    return 0;
  }
  std::printf("read the run in %.2f s; %zu images in %.2f s", result["load_s"].get<double>(),
              result["images"].size(), result["images_s"].get<double>());
  if (result.contains("tiles")) {
    std::printf("; %zu mesh tiles (%zu triangles, coarse level %zu) in %.2f s",
                result["tiles"]["tiles"].get<std::size_t>(), result["tiles"]["triangles"].get<std::size_t>(),
                result["tiles"]["coarse_triangles"].get<std::size_t>(), result["tiles_s"].get<double>());
  }
  std::printf("\n");
  return 0;
}

}  // namespace pipeslam
