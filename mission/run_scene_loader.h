// Builds the renderer's scene from a run folder and the world it names (world.yaml inside the
// folder): network, labels, route, trajectories with their APE per pose, the map and its mesh
// tiles. Files a run has not written yet are left out, so a run in progress still renders.
#pragma once

#include <filesystem>
#include <memory>

#include "run_scene.h"

namespace pipeslam {

struct WorldGeometry;

struct SceneRequest {
  bool map = true;               // read map/cloud.ply
  // Read map/mesh/tiles.json and its PLY tiles, or, for a run that kept its surface as the GLB
  // tiles alone, tiles/tileset.json and its GLBs.
  bool mesh = true;
  bool surface_distance = false; // each drawn map point's distance to the world's true surface
  std::size_t max_map_points = 1500000;  // the cloud is thinned to this on loading
  std::size_t max_trajectory_points = 20000;
};

// Throws std::runtime_error("<path>: <what is wrong>") for a folder that is not a run.
// geometry: the world's geometry when the caller has it (a run in this process); otherwise it
// is built from world.yaml when surface distances are asked for.
RunScene LoadRunScene(const std::filesystem::path& run_dir, const SceneRequest& request,
                      const WorldGeometry* geometry = nullptr);

}  // namespace pipeslam
