// The standard pictures and mesh tiles of a run folder: images/overview.png, map.png, ape.png
// and the interior at a quarter, half and three quarters of the route; tiles/ (GLB + 3D Tiles
// tileset.json) from the surface mesh. Used by `pipeslam run` and `pipeslam render`.
#pragma once

#include <nlohmann/json.hpp>

#include "run_folder.h"

namespace pipeslam {

struct WorldGeometry;

struct RunPicturesSettings {
  int width_px = 1280, height_px = 720;
  bool tiles = true;
};

// Returns {"images": [...], "load_s", "images_s", "tiles": {...}, "tiles_s"}; files are
// registered with the folder (the caller writes the manifest).
nlohmann::json WriteRunPictures(RunFolder& folder, const WorldGeometry* geometry,
                                const RunPicturesSettings& settings);

}  // namespace pipeslam
