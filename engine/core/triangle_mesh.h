// An indexed triangle mesh in world coordinates, with the checks a closed surface must pass.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <array>
#include <cstdint>
#include <vector>

namespace pipeslam {

// The same in single precision with 32-bit indices: what the PLY files hold, the map's surface
// tiles are and the renderer draws (a map's vertices are centimetres apart, kilometres from the
// origin: float's 0.5 mm at 4 km is enough).
struct FloatMesh {
  std::vector<Eigen::Vector3f> vertices;
  std::vector<std::array<std::uint32_t, 3>> triangles;
};

struct TriangleMesh {
  std::vector<Eigen::Vector3d> vertices;
  std::vector<Eigen::Vector3i> triangles;  // counter-clockwise seen from the side normals face

  int AddVertex(const Eigen::Vector3d& p) {
    vertices.push_back(p);
    return static_cast<int>(vertices.size()) - 1;
  }
  void Append(const TriangleMesh& other);
};

struct ClosednessReport {
  long boundary_edges = 0;       // used by one triangle
  long non_manifold_edges = 0;   // used by three or more
  long misoriented_edges = 0;    // used twice in the same direction
  long degenerate_triangles = 0; // repeated vertex index
  bool Closed() const {
    return boundary_edges == 0 && non_manifold_edges == 0 && misoriented_edges == 0 &&
           degenerate_triangles == 0;
  }
};

ClosednessReport CheckClosed(const TriangleMesh& mesh);
double SurfaceArea(const TriangleMesh& mesh);
// Signed volume by the divergence theorem: positive when normals face outwards, negative for a
// closed mesh whose normals face inwards (a pipe interior seen from inside).
double SignedVolume(const TriangleMesh& mesh);

}  // namespace pipeslam
