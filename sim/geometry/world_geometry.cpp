#include "geometry/world_geometry.h"

#include "cad/cad_mesh.h"
#include "geometry/pipe_mesh.h"
#include "geometry/room_mesh.h"

namespace pipeslam {

WorldGeometry WorldGeometry::Build(const World& world) {
  WorldGeometry g;
  if (world.kind == World::Kind::kPipes) {
    if (world.mesh) {
      CadImportOptions options;
      options.metres_per_unit = world.mesh->metres_per_unit;
      options.up = world.mesh->y_up ? UpAxis::kY : UpAxis::kZ;
      g.mesh = LoadUntrustedCadMesh(world.mesh->file, options).mesh;
    } else {
      g.mesh = BuildPipeMesh(world.network);
    }
    for (const auto& n : world.network.nodes) {
      if (n.type == NodeType::kOpening) g.openings.push_back(n.world_p);
    }
  } else {
    g.mesh = BuildRoomMesh(world.room);
  }
  g.path = RoutePath::FromWorld(world);
  g.caster = std::make_unique<RayCaster>(g.mesh);
  return g;
}

}  // namespace pipeslam
