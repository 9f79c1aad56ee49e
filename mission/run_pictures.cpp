#include "run_pictures.h"

#include <chrono>
#include <cstdio>

#include "mesh_tiles.h"
#include "pipe_fit.h"
#include "run_scene_loader.h"
#include "views.h"

namespace pipeslam {

namespace {

double SecondsSince(std::chrono::steady_clock::time_point t) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t).count();
}

}  // namespace

nlohmann::json WriteRunPictures(RunFolder& folder, const WorldGeometry* geometry,
                                const RunPicturesSettings& settings) {
  nlohmann::json out;
  auto t = std::chrono::steady_clock::now();
  SceneRequest request;
  request.surface_distance = true;
  RunScene scene = LoadRunScene(folder.Root(), request, geometry);
  out["load_s"] = SecondsSince(t);

  t = std::chrono::steady_clock::now();
  nlohmann::json images = nlohmann::json::array();
  auto render = [&](ViewOptions options, const std::string& name) {
    options.width_px = settings.width_px;
    options.height_px = settings.height_px;
    WritePng(RenderView(scene, options), folder.Path(name));
    folder.Register(name, "image");
    images.push_back(name);
  };
  render({ViewKind::kOverview}, "images/overview.png");
  render({ViewKind::kMap}, "images/map.png");
  render({ViewKind::kApePlot}, "images/ape.png");
  if (!scene.route.empty()) {
    const double length = scene.route.back().s_m;
    for (double share : {0.25, 0.5, 0.75}) {
      ViewOptions interior{ViewKind::kInterior};
      interior.chainage_m = share * length;
      char name[64];
      std::snprintf(name, sizeof(name), "images/interior_%06.0fm.png", interior.chainage_m);
      render(interior, name);
    }
  }
  out["images"] = images;
  out["images_s"] = SecondsSince(t);

  if (settings.tiles) {
    t = std::chrono::steady_clock::now();
    // Each vertex coloured by its deviation from the pipe fitted to the map there.
    std::vector<SceneMesh> meshes = std::move(scene.mesh_tiles);
    MeasureTilesAgainstThePipe(scene, meshes);
    const TilesetSummary tiles = WriteTileset(meshes, folder.Path("tiles"));
    folder.Register("tiles/tileset.json", "tiles/tileset");
    if (tiles.tiles > 0) folder.Register("tiles/coarse.glb", "tiles/glb");
    for (const SceneMesh& tile : meshes) {
      if (tile.triangles.empty()) continue;
      folder.Register("tiles/" + tile.name + ".glb", "tiles/glb");
    }
    out["tiles"] = {{"tiles", tiles.tiles}, {"triangles", tiles.triangles},
                    {"coarse_triangles", tiles.coarse_triangles}, {"bytes", tiles.bytes}};
    out["tiles_s"] = SecondsSince(t);
  }
  return out;
}

}  // namespace pipeslam
