#include "cad/network_extraction.h"

#include <Eigen/Geometry>
#include <Eigen/Eigenvalues>

#include <algorithm>
#include <array>
#include <cmath>
#include <deque>
#include <functional>
#include <map>
#include <numeric>
#include <optional>
#include <random>
#include <set>
#include <stdexcept>
#include <thread>
#include <cstdint>
#include <cstdio>

#include "geometry/ray_caster.h"

namespace pipeslam {

namespace {

// The 26 grid directions, turned a little off the axes: CAD models are axis-aligned as often
// as the voxel grid is, and a ray along a mesh edge slips between its two triangles.
std::vector<Eigen::Vector3d> SphereDirections() {
  const Eigen::Matrix3d turn = Eigen::AngleAxisd(0.061, Eigen::Vector3d(0.3, 0.5, 0.81).normalized()).toRotationMatrix();
  std::vector<Eigen::Vector3d> d;
  for (int x = -1; x <= 1; ++x)
    for (int y = -1; y <= 1; ++y)
      for (int z = -1; z <= 1; ++z)
        if (x || y || z) d.push_back(turn * Eigen::Vector3d(x, y, z).normalized());
  return d;
}

double Median(std::vector<double> v) {
  if (v.empty()) return 0.0;
  std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
  return v[v.size() / 2];
}

struct Grid {
  Eigen::Vector3d origin;
  double h = 0.0;
  int nx = 0, ny = 0, nz = 0;
  std::size_t Index(int x, int y, int z) const { return (static_cast<std::size_t>(z) * ny + y) * nx + x; }
  bool Inside(int x, int y, int z) const { return x >= 0 && y >= 0 && z >= 0 && x < nx && y < ny && z < nz; }
  Eigen::Vector3d Centre(int x, int y, int z) const { return origin + h * Eigen::Vector3d(x + 0.5, y + 0.5, z + 0.5); }
  std::array<int, 3> Cell(std::size_t i) const {
    return {static_cast<int>(i % static_cast<std::size_t>(nx)), static_cast<int>((i / static_cast<std::size_t>(nx)) % static_cast<std::size_t>(ny)),
            static_cast<int>(i / (static_cast<std::size_t>(nx) * static_cast<std::size_t>(ny)))};
  }
  Eigen::Vector3d Centre(std::size_t i) const {
    const auto [x, y, z] = Cell(i);
    return Centre(x, y, z);
  }
};

// Labels with `id` the cells of a 3x3x3 neighbourhood reachable from `start` by `steps`
// through cells `open` accepts (never the centre, cell 13).
template <typename Open>
void FillNeighbourhood(int start, const std::vector<std::array<int, 3>>& steps, Open open, std::array<int, 27>& label,
                       int id) {
  std::vector<int> stack = {start};
  label[static_cast<std::size_t>(start)] = id;
  while (!stack.empty()) {
    const int c = stack.back();
    stack.pop_back();
    const int cx = c % 3 - 1, cy = (c / 3) % 3 - 1, cz = c / 9 - 1;
    for (const auto& st : steps) {
      const int x = cx + st[0], y = cy + st[1], z = cz + st[2];
      if (std::abs(x) > 1 || std::abs(y) > 1 || std::abs(z) > 1) continue;
      const int j = (z + 1) * 9 + (y + 1) * 3 + (x + 1);
      if (j == 13 || label[static_cast<std::size_t>(j)] || !open(x, y, z, j)) continue;
      label[static_cast<std::size_t>(j)] = id;
      stack.push_back(j);
    }
  }
}

// Simple-point test on the 3x3x3 neighbourhood (foreground 26-connected, background
// 6-connected): removing the centre changes no topology.
bool IsSimple(const std::array<bool, 27>& n) {
  static const std::vector<std::array<int, 3>> all26 = [] {
    std::vector<std::array<int, 3>> v;
    for (int dz = -1; dz <= 1; ++dz)
      for (int dy = -1; dy <= 1; ++dy)
        for (int dx = -1; dx <= 1; ++dx)
          if (dx || dy || dz) v.push_back({dx, dy, dz});
    return v;
  }();
  static const std::vector<std::array<int, 3>> six = {{1, 0, 0}, {-1, 0, 0}, {0, 1, 0}, {0, -1, 0}, {0, 0, 1}, {0, 0, -1}};
  // Foreground components in N26 without the centre.
  std::array<int, 27> label{};
  int components = 0;
  for (int i = 0; i < 27; ++i) {
    if (i == 13 || !n[static_cast<std::size_t>(i)] || label[static_cast<std::size_t>(i)]) continue;
    if (++components > 1) return false;
    FillNeighbourhood(i, all26, [&](int, int, int, int j) { return n[static_cast<std::size_t>(j)]; }, label, components);
  }
  if (components != 1) return false;
  // Background components in N18, 6-connected, that touch the centre's 6-neighbours.
  std::array<int, 27> bl{};
  int background = 0;
  for (const auto& st : six) {
    const int i = (st[2] + 1) * 9 + (st[1] + 1) * 3 + (st[0] + 1);
    if (n[static_cast<std::size_t>(i)] || bl[static_cast<std::size_t>(i)]) continue;
    if (++background > 1) return false;
    FillNeighbourhood(i, six, [&](int x, int y, int z, int j) {
      return std::abs(x) + std::abs(y) + std::abs(z) <= 2 && !n[static_cast<std::size_t>(j)];
    }, bl, background);
  }
  return background == 1;
}

struct CrossSection {
  bool ok = false;
  Eigen::Vector3d centre;
  double radius = 0.0, width = 0.0, height = 0.0, clear = 0.0;
  double below = 0.0;      // from the centre down to the lowest wall point (the floor)
  double roundness = 0.0;  // (farthest - nearest wall) / median distance: 0 for a circle
  bool closed = false;     // every ray met the wall (no part of it past an open end)
};

// The wall around p in the plane normal to t: centroid of the hits, median distance, extents.
// Rays against the wall only: the mesh's first `walls` triangles; a hit on a cap over an
// open end (appended after them) is no wall.
struct WallRays {
  const RayCaster& caster;
  std::size_t walls;
  std::optional<double> Cast(const Ray& ray) const {
    const auto hit = caster.CastHit(ray);
    if (!hit || static_cast<std::size_t>(hit->triangle) >= walls) return std::nullopt;
    return hit->distance_m;
  }
};

CrossSection Section(const WallRays& caster, const Eigen::Vector3d& p, const Eigen::Vector3d& t, double reach) {
  Eigen::Vector3d u = t.cross(Eigen::Vector3d::UnitZ());
  if (u.norm() < 0.3) u = t.cross(Eigen::Vector3d::UnitX());
  u.normalize();
  Eigen::Vector3d v = t.cross(u).normalized();
  if (v.z() < 0) v = -v;  // up, for a pipe that is not vertical
  const int k = 32;
  std::vector<double> d(k, -1.0);
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  int hits = 0;
  for (int i = 0; i < k; ++i) {
    const double a = 2.0 * M_PI * i / k;
    const Eigen::Vector3d dir = std::cos(a) * u + std::sin(a) * v;
    if (const auto r = caster.Cast({p, dir, reach})) {
      d[i] = *r;
      sum += p + *r * dir;
      ++hits;
    }
  }
  CrossSection s;
  if (hits < k * 7 / 8) return s;
  s.ok = true;
  s.closed = hits == k;
  s.centre = sum / hits;
  std::vector<double> valid;
  for (double x : d) if (x > 0) valid.push_back(x);
  s.radius = Median(valid);
  s.clear = 1e9;
  for (int i = 0; i < k / 2; ++i) {
    if (d[i] > 0 && d[i + k / 2] > 0) s.clear = std::min(s.clear, d[i] + d[i + k / 2]);
  }
  // Extents of the profile about the centroid (u across, v up), from the same wall points.
  double u_lo = 0.0, u_hi = 0.0, v_lo = 0.0, v_hi = 0.0, nearest = 1e9, farthest = 0.0;
  for (int i = 0; i < k; ++i) {
    if (d[i] <= 0) continue;
    const double a = 2.0 * M_PI * i / k;
    const Eigen::Vector3d q = p + d[i] * (std::cos(a) * u + std::sin(a) * v) - s.centre;
    u_lo = std::min(u_lo, q.dot(u)), u_hi = std::max(u_hi, q.dot(u));
    v_lo = std::min(v_lo, q.dot(v)), v_hi = std::max(v_hi, q.dot(v));
    nearest = std::min(nearest, q.norm()), farthest = std::max(farthest, q.norm());
  }
  s.width = u_hi - u_lo;
  s.height = v_hi - v_lo;
  s.below = -v_lo;
  s.roundness = s.radius > 0 && farthest > 0 ? (farthest - nearest) / s.radius : 0.0;
  return s;
}

struct Line {
  Eigen::Vector3d point, direction;
};

Line FitLine(const std::vector<Eigen::Vector3d>& pts) {
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const auto& p : pts) mean += p;
  mean /= static_cast<double>(pts.size());
  Eigen::Matrix3d c = Eigen::Matrix3d::Zero();
  for (const auto& p : pts) c += (p - mean) * (p - mean).transpose();
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(c);
  Eigen::Vector3d dir = es.eigenvectors().col(2);
  if (dir.dot(pts.back() - pts.front()) < 0) dir = -dir;
  return {mean, dir};
}

// Least-squares point nearest to all lines.
Eigen::Vector3d NearestToLines(const std::vector<Line>& lines) {
  Eigen::Matrix3d a = Eigen::Matrix3d::Zero();
  Eigen::Vector3d b = Eigen::Vector3d::Zero();
  for (const Line& l : lines) {
    const Eigen::Matrix3d m = Eigen::Matrix3d::Identity() - l.direction * l.direction.transpose();
    a += m;
    b += m * l.point;
  }
  return a.ldlt().solve(b);
}

// Triangles whose three corners (to within tol) another triangle repeats with the opposite
// winding.
std::vector<bool> TwoSidedTriangles(const TriangleMesh& mesh, double tol) {
  using Key = std::array<std::int64_t, 9>;
  auto corner = [&](int v) {
    const Eigen::Vector3d& p = mesh.vertices[static_cast<std::size_t>(v)];
    return std::array<std::int64_t, 3>{std::llround(p.x() / tol), std::llround(p.y() / tol), std::llround(p.z() / tol)};
  };
  // Key: the corners from the smallest one on, in winding order; the reversed face has the
  // same corners in the other order.
  auto key = [&](std::array<std::array<std::int64_t, 3>, 3> c) {
    const int first = static_cast<int>(std::min_element(c.begin(), c.end()) - c.begin());
    Key k{};
    for (int j = 0; j < 3; ++j)
      for (int a = 0; a < 3; ++a) k[static_cast<std::size_t>(3 * j + a)] = c[static_cast<std::size_t>((first + j) % 3)][static_cast<std::size_t>(a)];
    return k;
  };
  std::map<Key, std::vector<std::size_t>> faces;
  std::vector<Key> reversed(mesh.triangles.size());
  for (std::size_t i = 0; i < mesh.triangles.size(); ++i) {
    const auto& t = mesh.triangles[i];
    faces[key({corner(t[0]), corner(t[1]), corner(t[2])})].push_back(i);
    reversed[i] = key({corner(t[0]), corner(t[2]), corner(t[1])});
  }
  std::vector<bool> out(mesh.triangles.size(), false);
  for (std::size_t i = 0; i < mesh.triangles.size(); ++i) out[i] = faces.count(reversed[i]) > 0;
  return out;
}

// Caps over the mesh's open ends: every loop of boundary edges (edges of one triangle, a face
// written twice counted once) closed by a fan about its centroid, the loop's points taken in
// angle order in its best-fit plane (pipe ends are round, vaulted or annular: star-shaped
// about the centre). Only the bore-voxel test sees them: without them a voxel near an open
// end sees the sky along the axis while one beside the wall does not, and the bore there
// becomes a ring that thins into loops.
struct OpenEnd {
  Eigen::Vector3d centre;
  double radius;  // farthest loop point from the centre
};

struct Caps {
  TriangleMesh mesh;
  std::vector<OpenEnd> ends;
};

Caps CapOpenEnds(const TriangleMesh& mesh, const std::vector<bool>& two_sided, double tol) {
  using Key = std::array<std::int64_t, 3>;
  auto key = [&](int v) {
    const Eigen::Vector3d& p = mesh.vertices[static_cast<std::size_t>(v)];
    return Key{std::llround(p.x() / tol), std::llround(p.y() / tol), std::llround(p.z() / tol)};
  };
  std::map<Key, int> id;
  std::vector<Eigen::Vector3d> point;
  auto vertex = [&](int v) {
    const auto [it, fresh] = id.try_emplace(key(v), static_cast<int>(point.size()));
    if (fresh) point.push_back(mesh.vertices[static_cast<std::size_t>(v)]);
    return it->second;
  };
  // Undirected edge use counts; of each two-sided pair only one copy counts.
  std::map<std::pair<int, int>, int> uses;
  std::set<std::array<int, 3>> seen_faces;
  for (std::size_t i = 0; i < mesh.triangles.size(); ++i) {
    const auto& t = mesh.triangles[i];
    std::array<int, 3> f = {vertex(t[0]), vertex(t[1]), vertex(t[2])};
    if (two_sided[i]) {
      std::array<int, 3> sorted = f;
      std::sort(sorted.begin(), sorted.end());
      if (!seen_faces.insert(sorted).second) continue;
    }
    for (int k = 0; k < 3; ++k) {
      const int a = f[static_cast<std::size_t>(k)], b = f[static_cast<std::size_t>((k + 1) % 3)];
      if (a != b) ++uses[{std::min(a, b), std::max(a, b)}];
    }
  }
  std::map<int, std::vector<int>> next;
  for (const auto& [e, n] : uses) {
    if (n != 1) continue;
    next[e.first].push_back(e.second);
    next[e.second].push_back(e.first);
  }
  Caps out;
  TriangleMesh& caps = out.mesh;
  std::set<int> done;
  for (const auto& [start, unused] : next) {
    if (done.count(start)) continue;
    std::vector<int> loop, stack = {start};
    done.insert(start);
    while (!stack.empty()) {
      const int v = stack.back();
      stack.pop_back();
      loop.push_back(v);
      for (int w : next[v]) if (done.insert(w).second) stack.push_back(w);
    }
    if (loop.size() < 3) continue;
    std::vector<Eigen::Vector3d> pts;
    for (int v : loop) pts.push_back(point[static_cast<std::size_t>(v)]);
    Eigen::Vector3d c = Eigen::Vector3d::Zero();
    for (const auto& q : pts) c += q;
    c /= static_cast<double>(pts.size());
    Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
    for (const auto& q : pts) cov += (q - c) * (q - c).transpose();
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(cov);
    const Eigen::Vector3d e1 = es.eigenvectors().col(2), e2 = es.eigenvectors().col(1);
    std::vector<std::pair<double, Eigen::Vector3d>> around;
    for (const auto& q : pts) around.push_back({std::atan2((q - c).dot(e2), (q - c).dot(e1)), q});
    std::sort(around.begin(), around.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
    double radius = 0.0;
    for (const auto& q : pts) radius = std::max(radius, (q - c).norm());
    out.ends.push_back({c, radius});
    const int centre = caps.AddVertex(c);
    const int first = static_cast<int>(caps.vertices.size());
    for (const auto& [a, q] : around) caps.AddVertex(q);
    const int n = static_cast<int>(around.size());
    for (int k = 0; k < n; ++k) caps.triangles.push_back({centre, first + k, first + (k + 1) % n});
  }
  return out;
}

void DouglasPeucker(const std::vector<Eigen::Vector3d>& p, int i, int j, double tol, std::vector<int>& keep) {
  double worst = 0.0;
  int at = -1;
  const Eigen::Vector3d d = (p[j] - p[i]).normalized();
  for (int k = i + 1; k < j; ++k) {
    const Eigen::Vector3d w = p[k] - p[i];
    const double dist = (w - w.dot(d) * d).norm();
    if (dist > worst) worst = dist, at = k;
  }
  if (at < 0 || worst <= tol) return;
  DouglasPeucker(p, i, at, tol, keep);
  keep.push_back(at);
  DouglasPeucker(p, at, j, tol, keep);
}

// What the stages of the extraction share: the mesh with its open ends capped and its
// triangles' normals, the ray casters over it, the bore's size and the voxel grid.
struct Extraction {
  Extraction(const TriangleMesh& m, const ExtractionSettings& s, ExtractedNetwork& o)
      : mesh(m), settings(s), out(o) {}
  const TriangleMesh& mesh;
  const ExtractionSettings& settings;
  ExtractedNetwork& out;
  Eigen::Vector3d lo, hi;
  double extent = 0.0;
  std::vector<bool> two_sided;
  Caps open_ends;
  TriangleMesh capped;
  std::vector<bool> capped_two_sided;
  std::vector<double> area;  // the wall's triangles only: samples come from them
  std::vector<Eigen::Vector3d> normal;
  std::optional<RayCaster> bore_caster;  // the capped mesh
  std::optional<WallRays> caster;        // the same, hits on the wall only
  bool inward = true;                    // the bore lies along the normals
  double bore = 0.0, h = 0.0;
  Grid g;
  std::vector<std::uint8_t> fg;  // bore voxels, then the skeleton
  std::vector<float> dist;       // each bore voxel's distance to the wall
};

struct Branch {
  int a, b;
  std::vector<Eigen::Vector3d> points;
};

// The skeleton's graph: junction voxels (degree >= 3) in clusters, every other non-2 voxel an
// end, and the branches between them.
struct Skeleton {
  std::vector<std::vector<std::size_t>> clusters;
  std::vector<Branch> branches;
};

struct Refined {
  int a, b;
  std::vector<Eigen::Vector3d> p;
  std::vector<CrossSection> s;
};

double PolylineLength(const std::vector<Eigen::Vector3d>& p) {
  double s = 0.0;
  for (std::size_t i = 1; i < p.size(); ++i) s += (p[i] - p[i - 1]).norm();
  return s;
}

int Degree(const std::vector<Branch>& branches, int node) {
  int d = 0;
  for (const Branch& b : branches) d += (b.a == node) + (b.b == node);
  return d;
}

// The mesh's two-sided faces, its open ends capped, its normals and the ray casters.
void PrepareSurfaces(Extraction& x) {
  const TriangleMesh& mesh = x.mesh;
  ExtractedNetwork& out = x.out;
  x.lo = mesh.vertices[0];
  x.hi = x.lo;
  for (const auto& v : mesh.vertices) x.lo = x.lo.cwiseMin(v), x.hi = x.hi.cwiseMax(v);
  x.extent = (x.hi - x.lo).norm();
  const double extent = x.extent;
  // Two-sided surfaces (SketchUp and other exporters write every face twice, once per side):
  // either copy may be the one a ray meets, so such a face tells no inside from outside.
  const double weld_m = 1e-6 * std::max(1.0, extent);  // corners closer than this are one
  x.two_sided = TwoSidedTriangles(mesh, weld_m);
  out.two_sided_triangles =
      static_cast<std::size_t>(std::count(x.two_sided.begin(), x.two_sided.end(), true));
  // One ray caster over the mesh with its open ends capped (caps face both ways): the bore
  // test sees the caps, everything else sees the wall only.
  x.capped = mesh;
  x.capped_two_sided = x.two_sided;
  x.open_ends = CapOpenEnds(mesh, x.two_sided, weld_m);
  out.capped_ends_triangles = x.open_ends.mesh.triangles.size();
  x.capped.Append(x.open_ends.mesh);
  x.capped_two_sided.resize(x.capped.triangles.size(), true);
  x.area.assign(mesh.triangles.size(), 0.0);
  x.normal.assign(x.capped.triangles.size(), Eigen::Vector3d::Zero());
  for (std::size_t i = 0; i < x.capped.triangles.size(); ++i) {
    const auto& t = x.capped.triangles[i];
    const Eigen::Vector3d n = (x.capped.vertices[t[1]] - x.capped.vertices[t[0]])
                                  .cross(x.capped.vertices[t[2]] - x.capped.vertices[t[0]]);
    if (i < x.area.size()) x.area[i] = 0.5 * n.norm();
    x.normal[i] = n.norm() > 0 ? Eigen::Vector3d(n.normalized()) : Eigen::Vector3d::Zero();
  }
  x.bore_caster.emplace(x.capped);
  x.caster.emplace(WallRays{*x.bore_caster, mesh.triangles.size()});
}

// Stage 1, the bore's size: rays across it along the normals (or against them if the mesh is
// wound the other way).
void MeasureBore(Extraction& x) {
  const TriangleMesh& mesh = x.mesh;
  const double extent = x.extent;
  const std::vector<bool>& two_sided = x.two_sided;
  const std::vector<Eigen::Vector3d>& normal = x.normal;
  const WallRays& caster = *x.caster;
  const std::vector<double>& area = x.area;
  std::mt19937 rng(1);
  std::discrete_distribution<std::size_t> pick(area.begin(), area.end());
  std::vector<double> along, against;
  for (int k = 0; k < 3000; ++k) {
    const std::size_t i = pick(rng);
    const auto& t = mesh.triangles[i];
    const Eigen::Vector3d c = (mesh.vertices[t[0]] + mesh.vertices[t[1]] + mesh.vertices[t[2]]) / 3.0;
    const double eps = 1e-4 * std::max(1.0, extent / 10.0);
    const auto up = caster.Cast({c + eps * normal[i], normal[i], extent});
    const auto down = caster.Cast({c - eps * normal[i], -normal[i], extent});
    if (two_sided[i]) {
      // The side that meets a wall faces the bore (the other sees the sky), or the shorter
      // one does when both do.
      if (up || down) {
        const double r = std::min(up.value_or(1e300), down.value_or(1e300)) + eps;
        along.push_back(r);
        against.push_back(r);
      }
      continue;
    }
    if (up) along.push_back(*up + eps);
    if (down) against.push_back(*down + eps);
  }
  // A single surface: the rays of one side cross the bore, those of the other escape (a few
  // find a far wall through an opening). A modelled wall: against the normals the ray crosses
  // the wall (thin); along them it crosses the bore from the inner surface, or escapes from
  // the outer one.
  x.inward = against.size() * 4 < along.size()   ? true
             : along.size() * 4 < against.size() ? false
                                                 : Median(along) >= Median(against);
  const std::vector<double>& across = x.inward ? along : against;
  if (across.size() < 100) throw std::runtime_error("no bore: rays across the surface find no opposite wall");
  x.out.bore_diameter_m = Median(across);
  x.bore = x.out.bore_diameter_m;
  x.h = std::max(0.004, x.bore / x.settings.cells_across_bore);
  x.out.cell_m = x.h;
}

// Stage 2, the bore as voxels: near the wall, and seeing the wall's inside in (nearly) every
// direction.
void BoreVoxels(Extraction& x) {
  const TriangleMesh& mesh = x.mesh;
  const ExtractionSettings& settings = x.settings;
  const double bore = x.bore, h = x.h, extent = x.extent;
  const Eigen::Vector3d lo = x.lo, hi = x.hi;
  const RayCaster& bore_caster = *x.bore_caster;
  const std::vector<Eigen::Vector3d>& normal = x.normal;
  const std::vector<bool>& capped_two_sided = x.capped_two_sided;
  const bool inward = x.inward;
  Grid& g = x.g;
  g.h = h;
  g.origin = lo - Eigen::Vector3d::Constant(h);
  const Eigen::Vector3d size = hi - lo + Eigen::Vector3d::Constant(2 * h);
  g.nx = static_cast<int>(std::ceil(size.x() / h));
  g.ny = static_cast<int>(std::ceil(size.y() / h));
  g.nz = static_cast<int>(std::ceil(size.z() / h));
  const double cells = static_cast<double>(g.nx) * g.ny * g.nz;
  if (cells > static_cast<double>(settings.max_cells)) {
    char what[200];
    std::snprintf(what, sizeof(what), "%.0f voxels of %.3f m (bore %.3f m over %.1f m) exceed the importer's %zu",
                  cells, h, bore, extent, settings.max_cells);
    throw std::runtime_error(what);
  }
  // Opposite directions next to each other: a voxel outside the pipe sees the sky one way or
  // the other within the first few rays.
  std::vector<Eigen::Vector3d> dirs;
  {
    const auto all = SphereDirections();
    for (std::size_t i = 0; i < all.size() / 2; ++i) dirs.push_back(all[i]), dirs.push_back(all[all.size() - 1 - i]);
  }
  std::vector<std::uint8_t>& fg = x.fg;
  std::vector<float>& dist = x.dist;
  fg.assign(static_cast<std::size_t>(cells), 0);
  dist.assign(fg.size(), 0.0f);
  // Only voxels within a bore of the wall can be bore: the wall sampled at half a voxel,
  // dilated by a bore (the bore estimate is at least a profile's width).
  {
    std::vector<std::uint8_t> near(fg.size(), 0);
    for (const auto& t : mesh.triangles) {
      const Eigen::Vector3d a = mesh.vertices[static_cast<std::size_t>(t[0])], b = mesh.vertices[static_cast<std::size_t>(t[1])],
                            c = mesh.vertices[static_cast<std::size_t>(t[2])];
      const double longest = std::max({(b - a).norm(), (c - b).norm(), (a - c).norm()});
      const int n = std::max(1, static_cast<int>(std::ceil(longest / (0.5 * h))));
      for (int i = 0; i <= n; ++i)
        for (int j = 0; i + j <= n; ++j) {
          const Eigen::Vector3d q = a + (b - a) * (static_cast<double>(i) / n) + (c - a) * (static_cast<double>(j) / n);
          const Eigen::Vector3d u = (q - g.origin) / h;
          const int x = static_cast<int>(u.x()), y = static_cast<int>(u.y()), z = static_cast<int>(u.z());
          if (g.Inside(x, y, z)) near[g.Index(x, y, z)] = 1;
        }
    }
    const int r = static_cast<int>(std::ceil(bore / h));
    // Separable box dilation, axis by axis, with a running count over the window.
    auto dilate = [&](int axis) {
      const int n[3] = {g.nx, g.ny, g.nz};
      const int len = n[axis];
      const std::size_t stride = axis == 0 ? 1 : axis == 1 ? static_cast<std::size_t>(g.nx) : static_cast<std::size_t>(g.nx) * g.ny;
      std::vector<std::uint8_t> line(static_cast<std::size_t>(len));
      for (int p = 0; p < n[(axis + 1) % 3]; ++p)
        for (int q = 0; q < n[(axis + 2) % 3]; ++q) {
          int c[3];
          c[axis] = 0, c[(axis + 1) % 3] = p, c[(axis + 2) % 3] = q;
          const std::size_t base = g.Index(c[0], c[1], c[2]);
          for (int i = 0; i < len; ++i) line[static_cast<std::size_t>(i)] = near[base + static_cast<std::size_t>(i) * stride];
          int count = 0;
          for (int i = 0; i < std::min(len, r); ++i) count += line[static_cast<std::size_t>(i)];
          for (int i = 0; i < len; ++i) {
            if (i + r < len) count += line[static_cast<std::size_t>(i + r)];
            if (i - r - 1 >= 0) count -= line[static_cast<std::size_t>(i - r - 1)];
            near[base + static_cast<std::size_t>(i) * stride] = count > 0;
          }
        }
    };
    dilate(0), dilate(1), dilate(2);
    fg.swap(near);  // fg holds the candidates until the ray test below decides
  }
  const double reach = 3.0 * bore;
  const int max_misses = 2, max_back = static_cast<int>(dirs.size()) / 4;  // of 26: 24 hits, 3/4 front faces
  auto classify = [&](int z0, int step, long& front) {
    for (int z = z0; z < g.nz; z += step)
      for (int y = 0; y < g.ny; ++y)
        for (int x = 0; x < g.nx; ++x) {
          const std::size_t i = g.Index(x, y, z);
          if (!fg[i]) continue;
          fg[i] = 0;
          const Eigen::Vector3d c = g.Centre(x, y, z);
          int misses = 0, back = 0;
          double nearest = 1e9;
          for (const auto& d : dirs) {
            const auto hit = bore_caster.CastHit({c, d, reach});
            if (!hit) {
              if (++misses > max_misses) break;
              continue;
            }
            nearest = std::min(nearest, hit->distance_m);
            // Front face seen from the bore: the wall's normal points back at us (inward mesh).
            const auto tri = static_cast<std::size_t>(hit->triangle);
            const double dot = d.dot(normal[tri]);
            if (!(capped_two_sided[tri] || (inward ? dot < 0 : dot > 0)) && ++back > max_back) break;
          }
          if (misses > max_misses || back > max_back) continue;
          fg[i] = 1;
          dist[i] = static_cast<float>(nearest);
          ++front;
        }
  };
  const int workers = static_cast<int>(std::max(1u, std::min(4u, std::thread::hardware_concurrency())));
  std::vector<long> fronts(static_cast<std::size_t>(workers), 0);
  {
    std::vector<std::thread> pool;
    for (int w = 0; w < workers; ++w) pool.emplace_back(classify, w, workers, std::ref(fronts[static_cast<std::size_t>(w)]));
    for (auto& t : pool) t.join();
  }
  const long front = std::accumulate(fronts.begin(), fronts.end(), 0L);
  x.out.bore_cells = static_cast<std::size_t>(front);
  if (front == 0) throw std::runtime_error("no bore: no voxel is enclosed by the wall");
}

// Stage 3, thinning, thinnest first, to a one-voxel skeleton (ends kept).
void Thin(Extraction& x) {
  const Grid& g = x.g;
  std::vector<std::uint8_t>& fg = x.fg;
  const std::vector<float>& dist = x.dist;
  auto neighbourhood = [&](int x, int y, int z) {
    std::array<bool, 27> n{};
    for (int dz = -1; dz <= 1; ++dz)
      for (int dy = -1; dy <= 1; ++dy)
        for (int dx = -1; dx <= 1; ++dx) {
          const int xx = x + dx, yy = y + dy, zz = z + dz;
          n[(dz + 1) * 9 + (dy + 1) * 3 + (dx + 1)] = g.Inside(xx, yy, zz) && fg[g.Index(xx, yy, zz)];
        }
    return n;
  };
  for (bool changed = true; changed;) {
    changed = false;
    std::vector<std::pair<float, std::size_t>> border;
    for (int z = 1; z + 1 < g.nz; ++z)
      for (int y = 1; y + 1 < g.ny; ++y)
        for (int x = 1; x + 1 < g.nx; ++x) {
          const std::size_t i = g.Index(x, y, z);
          if (!fg[i]) continue;
          if (fg[i - 1] && fg[i + 1] && fg[g.Index(x, y - 1, z)] && fg[g.Index(x, y + 1, z)] &&
              fg[g.Index(x, y, z - 1)] && fg[g.Index(x, y, z + 1)]) continue;
          border.push_back({dist[i], i});
        }
    std::sort(border.begin(), border.end());
    for (const auto& [d, i] : border) {
      const auto [x, y, z] = g.Cell(i);
      const auto n = neighbourhood(x, y, z);
      const int count = static_cast<int>(std::count(n.begin(), n.end(), true)) - 1;
      if (count <= 1) continue;  // an end of the skeleton
      if (!IsSimple(n)) continue;
      fg[i] = 0;
      changed = true;
    }
  }
}

// Stage 4, the skeleton as a graph.
Skeleton SkeletonGraph(Extraction& x) {
  const Grid& g = x.g;
  const std::vector<std::uint8_t>& fg = x.fg;
  Skeleton skeleton;
  std::map<std::size_t, std::vector<std::size_t>> adjacent;
  for (std::size_t i = 0; i < fg.size(); ++i) {
    if (!fg[i]) continue;
    const auto [x, y, z] = g.Cell(i);
    auto& list = adjacent[i];
    for (int dz = -1; dz <= 1; ++dz)
      for (int dy = -1; dy <= 1; ++dy)
        for (int dx = -1; dx <= 1; ++dx) {
          if (!dx && !dy && !dz) continue;
          const int xx = x + dx, yy = y + dy, zz = z + dz;
          if (g.Inside(xx, yy, zz) && fg[g.Index(xx, yy, zz)]) list.push_back(g.Index(xx, yy, zz));
        }
  }
  x.out.skeleton_cells = adjacent.size();

  auto centre_of = [&](std::size_t i) { return g.Centre(i); };
  // Junction voxels (degree >= 3) in clusters; every other non-2 voxel is an end.
  std::map<std::size_t, int> node_of;
  std::vector<std::vector<std::size_t>>& clusters = skeleton.clusters;
  for (const auto& [i, list] : adjacent) {
    if (list.size() == 2 || node_of.count(i)) continue;
    const bool junction = list.size() >= 3;
    std::vector<std::size_t> cluster = {i};
    node_of[i] = static_cast<int>(clusters.size());
    for (std::size_t k = 0; k < cluster.size() && junction; ++k) {
      for (std::size_t j : adjacent[cluster[k]]) {
        if (adjacent[j].size() >= 3 && !node_of.count(j)) {
          node_of[j] = static_cast<int>(clusters.size());
          cluster.push_back(j);
        }
      }
    }
    clusters.push_back(cluster);
  }
  std::vector<Branch>& branches = skeleton.branches;
  std::map<std::pair<std::size_t, std::size_t>, bool> walked;
  for (const auto& [start, node] : node_of) {
    for (std::size_t next : adjacent[start]) {
      if (node_of.count(next) && node_of[next] == node) continue;
      if (walked[{start, next}]) continue;
      std::vector<Eigen::Vector3d> pts = {centre_of(start)};
      std::size_t prev = start, cur = next;
      while (!node_of.count(cur)) {
        pts.push_back(centre_of(cur));
        const auto& list = adjacent[cur];
        const std::size_t following = list[0] == prev ? list[1] : list[0];
        prev = cur;
        cur = following;
      }
      pts.push_back(centre_of(cur));
      walked[{start, next}] = true;
      walked[{cur, prev}] = true;
      branches.push_back({node, node_of[cur], pts});
    }
  }
  if (branches.empty()) throw std::runtime_error("no centreline: the bore thinned to nothing (a closed cavity?)");
  return skeleton;
}

// The skeleton's noise taken out: forks whose spurs were pruned joined through, a capped end's
// twin forks and short spurs dropped, a junction's knot of branches merged into one node, and
// the part of each branch inside a junction cut.
void PruneSkeleton(const Extraction& x, Skeleton& skeleton) {
  const double bore = x.bore;
  const ExtractionSettings& settings = x.settings;
  const Caps& open_ends = x.open_ends;
  std::vector<Branch>& branches = skeleton.branches;
  std::vector<std::vector<std::size_t>>& clusters = skeleton.clusters;
  auto degree = [&](int node) { return Degree(branches, node); };
  auto length = [](const std::vector<Eigen::Vector3d>& p) { return PolylineLength(p); };
  // A fork whose spurs were pruned joins just two branches: one branch through it (a tall
  // profile's skeleton grows a comb of spurs off a stair-stepped wall). A short loop from a
  // junction back to itself is a knot of its skeleton, not a pipe. One change per call.
  auto join_through_forks = [&]() {
    for (std::size_t k = 0; k < branches.size(); ++k) {
      if (branches[k].a == branches[k].b && length(branches[k].points) < 3.0 * bore) {
        branches.erase(branches.begin() + static_cast<long>(k));
        return true;
      }
    }
    for (std::size_t k = 0; k < branches.size(); ++k) {
      for (int side = 0; side < 2; ++side) {
        const int node = side == 0 ? branches[k].a : branches[k].b;
        if (degree(node) != 2 || branches[k].a == branches[k].b) continue;
        std::size_t other = branches.size();
        for (std::size_t j = 0; j < branches.size(); ++j) {
          if (j != k && (branches[j].a == node || branches[j].b == node)) other = j;
        }
        if (other == branches.size() || branches[other].a == branches[other].b) continue;
        // first ends at the fork, second starts there.
        Branch first = branches[k], second = branches[other];
        if (first.b != node) std::swap(first.a, first.b), std::reverse(first.points.begin(), first.points.end());
        if (second.a != node) std::swap(second.a, second.b), std::reverse(second.points.begin(), second.points.end());
        first.points.insert(first.points.end(), second.points.begin() + 1, second.points.end());
        first.b = second.b;
        branches.erase(branches.begin() + static_cast<long>(std::max(k, other)));
        branches.erase(branches.begin() + static_cast<long>(std::min(k, other)));
        branches.push_back(std::move(first));
        return true;
      }
    }
    return false;
  };
  // At a capped end of a tall or square profile the skeleton forks towards the corners: of
  // the end branches that reach the same open end from a fork, the one ending nearest the
  // end's centre stays.
  auto prune_twin_ends = [&]() {
    for (const OpenEnd& e : open_ends.ends) {
      std::size_t keep = branches.size();
      double keep_d = 1e300;
      std::vector<std::size_t> here;
      for (std::size_t k = 0; k < branches.size(); ++k) {
        const Branch& b = branches[k];
        const bool a_end = degree(b.a) == 1, b_end = degree(b.b) == 1;
        if (a_end == b_end || degree(a_end ? b.b : b.a) < 3) continue;
        const double d = ((a_end ? b.points.front() : b.points.back()) - e.centre).norm();
        if (d > e.radius + 0.5 * bore) continue;
        here.push_back(k);
        if (d < keep_d) keep_d = d, keep = k;
      }
      if (here.size() < 2) continue;
      for (std::size_t j = here.size(); j-- > 0;) {
        if (here[j] != keep) branches.erase(branches.begin() + static_cast<long>(here[j]));
      }
      return true;
    }
    return false;
  };
  // Spurs: short branches from an end to a fork.
  auto prune_spurs = [&]() {
    for (std::size_t k = 0; k < branches.size(); ++k) {
      const Branch& b = branches[k];
      const bool a_end = degree(b.a) == 1, b_end = degree(b.b) == 1;
      if (a_end == b_end) continue;
      if (degree(a_end ? b.b : b.a) < 3) continue;
      if (length(b.points) >= settings.spur_factor * bore) continue;
      branches.erase(branches.begin() + static_cast<long>(k));
      return true;
    }
    return false;
  };
  while (join_through_forks() || prune_twin_ends() || prune_spurs()) {
  }

  // A junction's skeleton is a knot of short branches between several junction voxels: every
  // junction cluster joined to another by a branch shorter than the bore is one junction.
  std::vector<int> parent(clusters.size());
  std::iota(parent.begin(), parent.end(), 0);
  std::function<int(int)> root = [&](int c) { return parent[static_cast<std::size_t>(c)] == c ? c : parent[static_cast<std::size_t>(c)] = root(parent[static_cast<std::size_t>(c)]); };
  for (const Branch& b : branches) {
    if (degree(b.a) >= 3 && degree(b.b) >= 3 && length(b.points) < 1.2 * bore) parent[static_cast<std::size_t>(root(b.a))] = root(b.b);
  }
  {
    std::vector<Branch> external;
    for (Branch b : branches) {
      b.a = root(b.a);
      b.b = root(b.b);
      if (b.a != b.b) external.push_back(std::move(b));
    }
    branches = std::move(external);
  }
  while (join_through_forks()) {
  }
  // Inside a junction the skeleton runs to its centre, not along a pipe: drop that part.
  for (Branch& b : branches) {
    for (int side = 0; side < 2; ++side) {
      if (degree(side == 0 ? b.a : b.b) < 3) continue;
      auto& p = b.points;
      if (side == 1) std::reverse(p.begin(), p.end());
      double s = 0.0;
      std::size_t cut = 0;
      while (cut + 1 < p.size() && s < 0.75 * bore) {
        s += (p[cut + 1] - p[cut]).norm();
        ++cut;
      }
      if (p.size() - cut >= 4) p.erase(p.begin(), p.begin() + static_cast<long>(cut));
      if (side == 1) std::reverse(p.begin(), p.end());
    }
  }
}

// Stage 5, every branch re-centred on its cross-sections.
std::vector<Refined> RecentreBranches(const Extraction& x, const Skeleton& skeleton) {
  const double bore = x.bore, h = x.h;
  const WallRays& caster = *x.caster;
  const std::vector<Branch>& branches = skeleton.branches;
  std::vector<Refined> refined;
  // The axis direction at point i of a polyline: the chord over about half a bore each side
  // (the voxel skeleton wanders by a cell or two, more in a tall profile).
  const std::size_t half_window = std::max<std::size_t>(3, static_cast<std::size_t>(std::lround(0.5 * bore / h)));
  auto tangent_at = [&](const std::vector<Eigen::Vector3d>& p, std::size_t i) -> std::optional<Eigen::Vector3d> {
    const std::size_t i0 = i >= half_window ? i - half_window : 0, i1 = std::min(p.size() - 1, i + half_window);
    if (i1 == i0 || (p[i1] - p[i0]).norm() < 1e-9) return std::nullopt;
    return (p[i1] - p[i0]).normalized();
  };
  for (const Branch& b : branches) {
    Refined r{b.a, b.b, b.points, {}};
    // Sections normal to the skeleton, then again normal to the re-centred line: a section
    // tilted by a wandering skeleton has a shifted centroid.
    for (int pass = 0; pass < 3; ++pass) {
      std::vector<Eigen::Vector3d> p;
      std::vector<CrossSection> sections;
      for (std::size_t i = 0; i < r.p.size(); ++i) {
        const auto t = tangent_at(r.p, i);
        if (!t) continue;
        CrossSection s = Section(caster, r.p[i], *t, 2.0 * bore);
        if (!s.ok) continue;
        // Twice, the second time from the better centre.
        const CrossSection s2 = Section(caster, s.centre, *t, 2.0 * bore);
        if (s2.ok) s = s2;
        p.push_back(s.centre);
        sections.push_back(s);
      }
      if (p.size() < 2) break;
      r.p = std::move(p);
      r.s = std::move(sections);
    }
    // A branch none of whose sections closed keeps its skeleton points but has no sections:
    // it is no pipe (the fuzz target found one, and a pop of the empty sections).
    if (r.p.size() < 2 || r.s.size() != r.p.size()) continue;
    refined.push_back(std::move(r));
  }
  if (refined.empty()) throw std::runtime_error("no centreline: no cross-section of the bore closes");
  return refined;
}

struct Walk {
  std::vector<Eigen::Vector3d> p;
  std::vector<CrossSection> s;
};

// Ends walk out along the axis while the wall still surrounds them, re-centred on every
// section (a thinned skeleton stops short of an open end, its last cells hooked).
Walk WalkOut(const Extraction& x, Eigen::Vector3d p, Eigen::Vector3d dir) {
  const double bore = x.bore, h = x.h;
  const WallRays& caster = *x.caster;
  Walk w;
  Eigen::Vector3d last = p;
  bool open = false;
  const std::size_t per_bore = static_cast<std::size_t>(std::ceil(bore / (0.5 * h)));
  for (int k = 0; k < 4000; ++k) {
    // The direction from the re-centred walk itself once it is a bore long (the skeleton's
    // direction is off by a degree or two in a tall profile, enough to cut the end short).
    if (w.p.size() >= per_bore && w.s.back().closed) {
      const std::vector<Eigen::Vector3d> recent(
          w.p.end() - static_cast<long>(std::min(w.p.size(), 2 * per_bore)), w.p.end());
      const Eigen::Vector3d fitted = FitLine(recent).direction;
      dir = fitted.dot(dir) >= 0 ? fitted : Eigen::Vector3d(-fitted);
    }
    const Eigen::Vector3d next = last + 0.5 * h * dir;
    const CrossSection s = Section(caster, next, dir, 2.0 * bore);
    if (!s.ok) {
      p = next;
      open = true;
      break;
    }
    // Re-centre across the axis only, so that the walk keeps moving; not from a section
    // that reaches past the open end (its centroid is pulled to the side still walled).
    const Eigen::Vector3d c =
        s.closed ? Eigen::Vector3d(s.centre - (s.centre - next).dot(dir) * dir) : next;
    w.p.push_back(c);
    w.s.push_back(s);
    last = c;
  }
  if (!open) return w;
  // Where the wall ends, to a millimetre or so: bisect between the last closed section and
  // the first open one.
  Eigen::Vector3d a = last, b = p;
  for (int k = 0; k < 10; ++k) {
    const Eigen::Vector3d m = 0.5 * (a + b);
    (Section(caster, m, dir, 2.0 * bore).ok ? a : b) = m;
  }
  if ((a - last).norm() > 1e-9) {
    w.p.push_back(a);
    w.s.push_back(w.s.empty() ? CrossSection{} : w.s.back());
  }
  return w;
}

// Each end of r that is an opening (one branch there) walked out to where the bore opens.
void WalkOutEnds(const Extraction& x, const std::map<int, int>& ends, Refined& r) {
  const double bore = x.bore;
  for (int side = 0; side < 2; ++side) {
    const int cluster = side == 0 ? r.a : r.b;
    if (ends.at(cluster) != 1) continue;
    if (side == 0) std::reverse(r.p.begin(), r.p.end()), std::reverse(r.s.begin(), r.s.end());
    // Drop the skeleton's hooked tip (half a bore), take the direction of the bore before
    // it, and walk out from there.
    double cut = 0.0;
    while (r.p.size() > 6 && cut < 0.5 * bore) {
      cut += (r.p[r.p.size() - 1] - r.p[r.p.size() - 2]).norm();
      r.p.pop_back();
      r.s.pop_back();
    }
    std::vector<Eigen::Vector3d> tail;
    double back = 0.0;
    for (std::size_t i = r.p.size(); i-- > 0 && (tail.size() < 3 || back < bore);) {
      if (!tail.empty()) back += (r.p[i] - tail.back()).norm();
      tail.push_back(r.p[i]);
    }
    std::reverse(tail.begin(), tail.end());
    const Line axis = FitLine(tail);
    Walk w = WalkOut(x, r.p.back(), axis.direction);
    if (!w.s.empty() && !w.s.back().ok) w.s.back() = r.s.back();
    for (std::size_t i = 0; i < w.p.size(); ++i) {
      r.p.push_back(w.p[i]);
      r.s.push_back(w.s[i].ok ? w.s[i] : r.s.back());
    }
    if (side == 0) std::reverse(r.p.begin(), r.p.end()), std::reverse(r.s.begin(), r.s.end());
  }
}

// r's centreline as straights and the point ranges of the bends between them: simplified by
// Douglas-Peucker, segments long enough are straights, runs of short ones one bend.
void SplitStraights(const Extraction& x, const Refined& r, std::vector<Line>* straights,
                    std::vector<std::pair<int, int>>* curves) {
  const double bore = x.bore;
  const ExtractionSettings& settings = x.settings;
  std::vector<int> keep = {0};
  DouglasPeucker(r.p, 0, static_cast<int>(r.p.size()) - 1, settings.simplify_factor * bore, keep);
  keep.push_back(static_cast<int>(r.p.size()) - 1);
  std::sort(keep.begin(), keep.end());
  // Segments long enough are straights; runs of short ones between two straights are one
  // bend (Douglas-Peucker cuts an arc into several chords).
  struct Segment {
    int i0, i1;
    bool straight;
  };
  std::vector<Segment> segments;
  for (std::size_t k = 0; k + 1 < keep.size(); ++k) {
    const double len =
        (r.p[static_cast<std::size_t>(keep[k + 1])] - r.p[static_cast<std::size_t>(keep[k])])
            .norm();
    segments.push_back({keep[k], keep[k + 1], len >= 1.5 * bore});
  }
  segments.front().straight = segments.back().straight = true;
  // Merge neighbouring straights (a slight kink is not a bend) and neighbouring curve chords.
  std::vector<Segment> merged;
  for (const Segment& seg : segments) {
    if (!merged.empty() && merged.back().straight == seg.straight && !seg.straight) {
      merged.back().i1 = seg.i1;
    } else {
      merged.push_back(seg);
    }
  }
  auto fit = [&](const Segment& seg, bool trim_start, bool trim_end) {
    std::vector<Eigen::Vector3d> run;
    const int margin = (seg.i1 - seg.i0) / 6;
    for (int i = seg.i0 + (trim_start ? margin : 0); i <= seg.i1 - (trim_end ? margin : 0); ++i) {
      run.push_back(r.p[static_cast<std::size_t>(i)]);
    }
    if (run.size() < 2)
      run = {r.p[static_cast<std::size_t>(seg.i0)], r.p[static_cast<std::size_t>(seg.i1)]};
    return FitLine(run);
  };
  for (std::size_t k = 0; k < merged.size(); ++k) {
    if (!merged[k].straight) {
      curves->push_back({merged[k].i0, merged[k].i1});
      continue;
    }
    if (k > 0 && merged[k - 1].straight) curves->push_back({merged[k].i0, merged[k].i0});
    straights->push_back(fit(merged[k], k > 0, k + 1 < merged.size()));
  }
}

// The radius of the bend between straights l0 and l1 (meeting at corner, turning by turn):
// from the arc's offset to the corner, refined by a circle fitted to the arc.
double BendRadius(const Refined& r, const Line& l0, const Line& l1,
                  const std::pair<int, int>& curve, const Eigen::Vector3d& corner, double turn) {
  double offset = 1e9;
  for (int i = curve.first; i <= curve.second; ++i) {
    offset = std::min(offset, (r.p[static_cast<std::size_t>(i)] - corner).norm());
  }
  double radius = offset / (1.0 / std::cos(turn / 2.0) - 1.0);
  // Refine with a circle fitted to the arc: the points nearer the corner than the tangent
  // points (R tan(turn / 2)), in the plane of the two straights.
  const Eigen::Vector3d axis = l0.direction.cross(l1.direction).normalized();
  const Eigen::Vector3d e1 = l0.direction, e2 = axis.cross(e1).normalized();
  for (int pass = 0; pass < 2; ++pass) {
    const double tangent = radius * std::tan(turn / 2.0);
    Eigen::Matrix3d a = Eigen::Matrix3d::Zero();
    Eigen::Vector3d rhs = Eigen::Vector3d::Zero();
    int used = 0;
    for (const auto& q : r.p) {
      if ((q - corner).norm() > tangent) continue;
      const double x = (q - corner).dot(e1), y = (q - corner).dot(e2);
      // Kasa fit: x^2 + y^2 + D x + E y + F = 0.
      const Eigen::Vector3d row(x, y, 1.0);
      a += row * row.transpose();
      rhs -= row * (x * x + y * y);
      ++used;
    }
    if (used < 8) break;
    const Eigen::Vector3d def = a.ldlt().solve(rhs);
    const double fitted =
        std::sqrt(std::max(0.0, 0.25 * (def[0] * def[0] + def[1] * def[1]) - def[2]));
    if (!(fitted > 0.0) || fitted > 10.0 * radius) break;
    radius = fitted;
  }
  return radius;
}

// Stage 6, straights and bends per branch (each end walked out to where the bore opens), the
// junctions where their straights meet.
void StraightsAndBends(const Extraction& x, const Skeleton& skeleton,
                       std::vector<Refined>& refined) {
  const ExtractionSettings& settings = x.settings;
  ExtractedNetwork& out = x.out;
  std::vector<Eigen::Vector3d> node_p(skeleton.clusters.size());
  for (std::size_t c = 0; c < skeleton.clusters.size(); ++c) {
    Eigen::Vector3d s = Eigen::Vector3d::Zero();
    for (std::size_t i : skeleton.clusters[c]) s += x.g.Centre(i);
    node_p[c] = s / static_cast<double>(skeleton.clusters[c].size());
  }
  std::map<int, std::vector<Line>> lines_at;  // the straights meeting at each node
  std::map<int, int> ends;
  for (const Refined& r : refined) ++ends[r.a], ++ends[r.b];

  std::vector<ExtractedNode>& nodes = out.nodes;
  std::map<int, int> world_node;  // cluster -> node index
  auto node_for = [&](int cluster, const std::string& type) {
    if (auto it = world_node.find(cluster); it != world_node.end()) return it->second;
    nodes.push_back({type, node_p[static_cast<std::size_t>(cluster)], 0.0});
    world_node[cluster] = static_cast<int>(nodes.size()) - 1;
    return world_node[cluster];
  };
  for (Refined& r : refined) {
    WalkOutEnds(x, ends, r);
    std::vector<Line> straights;
    std::vector<std::pair<int, int>> curves;  // point ranges of the bends, between straights
    SplitStraights(x, r, &straights, &curves);
    const int a = node_for(r.a, ends[r.a] == 1 ? "opening" : "junction");
    const int b = node_for(r.b, ends[r.b] == 1 ? "opening" : "junction");
    if (ends[r.a] == 1) nodes[static_cast<std::size_t>(a)].world_p = r.p.front();
    else lines_at[r.a].push_back(straights.front());
    if (ends[r.b] == 1) nodes[static_cast<std::size_t>(b)].world_p = r.p.back();
    else lines_at[r.b].push_back(straights.back());
    std::vector<int> chain = {a};
    for (std::size_t k = 0; k + 1 < straights.size() && k < curves.size(); ++k) {
      const Line& l0 = straights[k];
      const Line& l1 = straights[k + 1];
      const Eigen::Vector3d corner = NearestToLines({l0, l1});
      const double turn = std::acos(std::clamp(l0.direction.dot(l1.direction), -1.0, 1.0));
      if (turn < 2.0 * M_PI / 180.0) continue;  // not a bend
      const double radius = BendRadius(r, l0, l1, curves[k], corner, turn);
      nodes.push_back({"bend", corner, radius});
      chain.push_back(static_cast<int>(nodes.size()) - 1);
    }
    chain.push_back(b);
    std::vector<double> radii, widths, heights, below, roundness;
    double clear = 1e9;
    for (const CrossSection& s : r.s) {
      radii.push_back(s.radius);
      if (s.width > 0) widths.push_back(s.width);
      if (s.height > 0) heights.push_back(s.height);
      if (s.below > 0) below.push_back(s.below);
      roundness.push_back(s.roundness);
      clear = std::min(clear, s.clear);
    }
    for (std::size_t k = 0; k + 1 < chain.size(); ++k) {
      ExtractedPipe pipe;
      pipe.from = chain[k];
      pipe.to = chain[k + 1];
      pipe.inner_diameter_m = 2.0 * Median(radii);
      pipe.min_inner_m = clear;
      pipe.width_m = Median(widths);
      pipe.height_m = Median(heights);
      pipe.floor_below_axis_m = Median(below);
      pipe.circular = Median(roundness) < settings.round_tolerance;
      out.pipes.push_back(pipe);
    }
  }
  // Junctions where their straights meet; typed by how many pipes meet there.
  for (auto& [cluster, lines] : lines_at) {
    ExtractedNode& n = nodes[static_cast<std::size_t>(world_node[cluster])];
    if (lines.size() >= 2) n.world_p = NearestToLines(lines);
    n.type = lines.size() == 3 ? "tee" : lines.size() == 4 ? "four-way" : "junction-" + std::to_string(lines.size());
  }
  for (const ExtractedPipe& p : out.pipes) {
    out.centreline_length_m += (nodes[static_cast<std::size_t>(p.to)].world_p - nodes[static_cast<std::size_t>(p.from)].world_p).norm();
  }
}

}  // namespace

ExtractedNetwork ExtractPipeNetwork(const TriangleMesh& mesh, const ExtractionSettings& settings) {
  ExtractedNetwork out;
  Extraction x(mesh, settings, out);
  PrepareSurfaces(x);
  MeasureBore(x);
  BoreVoxels(x);
  Thin(x);
  Skeleton skeleton = SkeletonGraph(x);
  PruneSkeleton(x, skeleton);
  std::vector<Refined> refined = RecentreBranches(x, skeleton);
  StraightsAndBends(x, skeleton, refined);
  return out;
}

}  // namespace pipeslam
