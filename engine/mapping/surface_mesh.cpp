#include "mapping/surface_mesh.h"

#include <Eigen/LU>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <map>
#include <stdexcept>
#include <unordered_map>
#include <unordered_set>

#include "core/atomic_file.h"
#include "core/parallel_for.h"
#include "mapping/kd_tree.h"

namespace pipeslam {
namespace {

using Key = std::uint64_t;

Key Pack(std::int64_t x, std::int64_t y, std::int64_t z) {
  const auto a = [](std::int64_t v) { return static_cast<std::uint64_t>(v + (1 << 20)) & 0x1FFFFF; };
  return a(x) | (a(y) << 21) | (a(z) << 42);
}

std::array<std::int64_t, 3> Unpack(Key k) {
  const auto a = [](std::uint64_t v) { return static_cast<std::int64_t>(v & 0x1FFFFF) - (1 << 20); };
  return {a(k), a(k >> 21), a(k >> 42)};
}

struct EdgeHash {
  std::size_t operator()(const std::pair<Key, Key>& e) const {
    return std::hash<Key>()(e.first) ^ (std::hash<Key>()(e.second) * 0x9E3779B97F4A7C15ull);
  }
};

// The six tetrahedra of a cube around its main diagonal 0-7 (corner = x + 2y + 4z).
constexpr int kTets[6][4] = {{0, 1, 3, 7}, {0, 3, 2, 7}, {0, 2, 6, 7},
                             {0, 6, 4, 7}, {0, 4, 5, 7}, {0, 5, 1, 7}};

// One per thread: the k-d tree is shared (its searches only read), the cache is not.
class Field {
 public:
  Field(const std::vector<Eigen::Vector3f>& points, const std::vector<Eigen::Vector3f>& normals,
        const KdTree3f& tree, const SurfaceMeshSettings& s)
      : points_(points), normals_(normals), settings_(s), tree_(tree) {}
  // Signed distance at grid vertex v (local frame); NaN where the data is too far.
  float At(Key v) {
    const auto found = cache_.find(v);
    if (found != cache_.end()) return found->second;
    const Eigen::Vector3f p = Position(Unpack(v));
    float value = std::numeric_limits<float>::quiet_NaN();
    const int j = tree_.Nearest(p, static_cast<float>(settings_.max_gap_m));
    if (j >= 0) {
      const auto k = static_cast<std::size_t>(j);
      value = normals_[k].dot(p - points_[k]);
      if (value == 0.0f) value = 1e-7f;  // on the surface: counted on the free side
    }
    cache_[v] = value;
    return value;
  }
  Eigen::Vector3f Position(const std::array<std::int64_t, 3>& i) const {
    const float h = static_cast<float>(settings_.cell_m);
    return {h * i[0], h * i[1], h * i[2]};
  }

 private:
  const std::vector<Eigen::Vector3f>& points_;
  const std::vector<Eigen::Vector3f>& normals_;
  SurfaceMeshSettings settings_;
  const KdTree3f& tree_;
  std::unordered_map<Key, float> cache_;
};

void Decimate(SurfaceTile& tile, double cell_m) {
  std::unordered_map<Key, std::uint32_t> cluster_of;
  std::vector<Eigen::Vector3d> sum;
  std::vector<int> count;
  std::vector<std::uint32_t> remap(tile.vertices.size());
  for (std::size_t i = 0; i < tile.vertices.size(); ++i) {
    const Eigen::Vector3f& v = tile.vertices[i];
    const Key k = Pack(static_cast<std::int64_t>(std::floor(v.x() / cell_m)),
                       static_cast<std::int64_t>(std::floor(v.y() / cell_m)),
                       static_cast<std::int64_t>(std::floor(v.z() / cell_m)));
    const auto [it, inserted] = cluster_of.emplace(k, static_cast<std::uint32_t>(sum.size()));
    if (inserted) {
      sum.emplace_back(Eigen::Vector3d::Zero());
      count.push_back(0);
    }
    sum[it->second] += v.cast<double>();
    ++count[it->second];
    remap[i] = it->second;
  }
  std::vector<Eigen::Vector3f> vertices(sum.size());
  for (std::size_t c = 0; c < sum.size(); ++c) vertices[c] = (sum[c] / count[c]).cast<float>();
  std::vector<std::array<std::uint32_t, 3>> triangles;
  for (const auto& t : tile.triangles) {
    const std::array<std::uint32_t, 3> m = {remap[t[0]], remap[t[1]], remap[t[2]]};
    if (m[0] != m[1] && m[1] != m[2] && m[0] != m[2]) triangles.push_back(m);
  }
  tile.vertices = std::move(vertices);
  tile.triangles = std::move(triangles);
}

}  // namespace

double SurfaceTile::Area() const {
  double a = 0.0;
  for (const auto& t : triangles) {
    a += 0.5 * (vertices[t[1]] - vertices[t[0]]).cross(vertices[t[2]] - vertices[t[0]]).cast<double>().norm();
  }
  return a;
}

namespace {

// The points with their normals (from the nearest neighbours), each turned towards the nearest
// sensor position; points without a normal dropped.
void OrientedCloud(const std::vector<Eigen::Vector3f>& local,
                   const std::vector<Eigen::Vector3f>& views, const SurfaceMeshSettings& settings,
                   unsigned threads, std::vector<Eigen::Vector3f>& cloud,
                   std::vector<Eigen::Vector3f>& cloud_normals) {
  std::vector<Eigen::Vector3f> normals;
  {
    const KdTree3f near(local);
    normals = EstimateNormals(local, near, settings.normal_neighbours, threads);
  }
  const KdTree3f view_tree(views);
  ParallelFor(threads, [&](unsigned t) {
    for (std::size_t i = t; i < local.size(); i += threads) {
      Eigen::Vector3f& n = normals[i];
      if (!n.allFinite()) continue;
      const int v = view_tree.Nearest(local[i], std::numeric_limits<float>::infinity());
      if (n.dot(views[static_cast<std::size_t>(v)] - local[i]) < 0.0f) n = -n;
    }
  });
  for (std::size_t i = 0; i < local.size(); ++i) {
    if (!normals[i].allFinite()) continue;
    cloud.push_back(local[i]);
    cloud_normals.push_back(normals[i]);
  }
}

using TileCells = std::map<std::array<std::int64_t, 3>, std::unordered_set<Key>>;

// Active cells: those holding a point and all their neighbours, grouped by tile. Each thread
// fills the tiles that fall to it, reading every point in order: a tile's set is given its cells
// in the order one loop would give them, so it is that loop's set, in the same iteration order
// (which the tile's triangles follow).
TileCells ActiveCells(const std::vector<Eigen::Vector3f>& cloud, double h, int per_tile,
                      unsigned threads) {
  std::vector<TileCells> part(threads);
  ParallelFor(threads, [&](unsigned t) {
    TileCells& mine = part[t];
    for (const auto& p : cloud) {
      const std::int64_t cx = static_cast<std::int64_t>(std::floor(p.x() / h));
      const std::int64_t cy = static_cast<std::int64_t>(std::floor(p.y() / h));
      const std::int64_t cz = static_cast<std::int64_t>(std::floor(p.z() / h));
      const auto floor_div = [&](std::int64_t v) {
        return v >= 0 ? v / per_tile : -((-v + per_tile - 1) / per_tile);
      };
      for (int o = 0; o < 27; ++o) {
        const std::int64_t x = cx + o % 3 - 1, y = cy + (o / 3) % 3 - 1, z = cz + o / 9 - 1;
        const std::array<std::int64_t, 3> tile{floor_div(x), floor_div(y), floor_div(z)};
        // Neighbouring tiles fall to different threads; which thread has no bearing on the sets.
        if (static_cast<std::uint64_t>(tile[0] + tile[1] + tile[2]) % threads != t) continue;
        mine[tile].insert(Pack(x, y, z));
      }
    }
  });
  TileCells cells_by_tile;
  for (TileCells& m : part) cells_by_tile.merge(m);  // the threads' tiles are disjoint
  return cells_by_tile;
}

// One tile's surface by marching tetrahedra over its cells' signed distances, in world
// coordinates (the field's frame is shifted by snap).
SurfaceTile BuildTile(const std::array<std::int64_t, 3>& tile_index,
                      const std::unordered_set<Key>& cells, Field& field,
                      const SurfaceMeshSettings& settings, const Eigen::Vector3d& snap,
                      const Eigen::Vector3i& tile_offset) {
  SurfaceTile tile;
  tile.index = {static_cast<int>(tile_index[0]) + tile_offset.x(),
                static_cast<int>(tile_index[1]) + tile_offset.y(),
                static_cast<int>(tile_index[2]) + tile_offset.z()};
  std::unordered_map<std::pair<Key, Key>, std::uint32_t, EdgeHash> edge_vertex;
  const auto vertex_on = [&](Key a, float fa, Key b, float fb) {
    // A crossing at (or within 1e-4 of) a corner is that corner's vertex, shared by all its
    // edges; the triangles that collapse are dropped below.
    const float u0 = fa / (fa - fb);
    if (u0 < 1e-4f) b = a;
    if (u0 > 1.0f - 1e-4f) a = b;
    const std::pair<Key, Key> e = a < b ? std::make_pair(a, b) : std::make_pair(b, a);
    const auto found = edge_vertex.find(e);
    if (found != edge_vertex.end()) return found->second;
    const Eigen::Vector3f pa = field.Position(Unpack(a)), pb = field.Position(Unpack(b));
    const float u = a == b ? 0.0f : u0;
    tile.vertices.push_back(pa + u * (pb - pa));
    const auto id = static_cast<std::uint32_t>(tile.vertices.size() - 1);
    edge_vertex.emplace(e, id);
    return id;
  };
  for (Key cell : cells) {
    const auto c = Unpack(cell);
    Key corner[8];
    float f[8];
    bool valid = true;
    for (int k = 0; k < 8 && valid; ++k) {
      corner[k] = Pack(c[0] + (k & 1), c[1] + ((k >> 1) & 1), c[2] + ((k >> 2) & 1));
      f[k] = field.At(corner[k]);
      valid = std::isfinite(f[k]);
    }
    if (!valid) continue;
    for (const auto& t : kTets) {
      std::vector<int> in, out;  // in: negative (behind the wall), out: free space
      for (int k : t) (f[k] < 0.0f ? in : out).push_back(k);
      if (in.empty() || out.empty()) continue;
      // Winding from the exact (integer) corner coordinates, never from the interpolated
      // vertices: a sliver's numerical normal could flip it. For a positively oriented
      // tetrahedron (a, b, c, d) the triangle (ab, ac, ad) faces away from a, and the quad
      // (i0o0, i0o1, i1o1, i1o0) of a positive (i0, i1, o0, o1) faces the o side.
      const auto orientation = [&](int a, int b, int c, int d) {
        const auto pa = Unpack(corner[a]), pb = Unpack(corner[b]), pc = Unpack(corner[c]),
                   pd = Unpack(corner[d]);
        Eigen::Matrix3d m;
        for (int r = 0; r < 3; ++r) {
          m(r, 0) = static_cast<double>(pb[r] - pa[r]);
          m(r, 1) = static_cast<double>(pc[r] - pa[r]);
          m(r, 2) = static_cast<double>(pd[r] - pa[r]);
        }
        return m.determinant() > 0.0;
      };
      std::vector<std::uint32_t> poly;
      if (in.size() == 1 || out.size() == 1) {
        const bool apex_in = in.size() == 1;
        const int apex = apex_in ? in[0] : out[0];
        std::vector<int> others = apex_in ? out : in;
        if (!orientation(apex, others[0], others[1], others[2])) std::swap(others[1], others[2]);
        if (!apex_in) std::swap(others[1], others[2]);  // face towards the free apex
        for (int k : others) poly.push_back(vertex_on(corner[apex], f[apex], corner[k], f[k]));
      } else {
        if (!orientation(in[0], in[1], out[0], out[1])) std::swap(out[0], out[1]);
        poly = {vertex_on(corner[in[0]], f[in[0]], corner[out[0]], f[out[0]]),
                vertex_on(corner[in[0]], f[in[0]], corner[out[1]], f[out[1]]),
                vertex_on(corner[in[1]], f[in[1]], corner[out[1]], f[out[1]]),
                vertex_on(corner[in[1]], f[in[1]], corner[out[0]], f[out[0]])};
      }
      for (std::size_t j = 1; j + 1 < poly.size(); ++j) {
        const std::array<std::uint32_t, 3> tri = {poly[0], poly[j], poly[j + 1]};
        if (tri[0] == tri[1] || tri[1] == tri[2] || tri[0] == tri[2]) continue;
        tile.triangles.push_back(tri);
      }
    }
  }
  if (settings.decimate_cell_m > 0.0) Decimate(tile, settings.decimate_cell_m);
  // Back to world coordinates.
  const Eigen::Vector3f shift = snap.cast<float>();
  tile.min = Eigen::Vector3f::Constant(std::numeric_limits<float>::max());
  tile.max = -tile.min;
  for (auto& v : tile.vertices) {
    v += shift;
    tile.min = tile.min.cwiseMin(v);
    tile.max = tile.max.cwiseMax(v);
  }
  return tile;
}

}  // namespace

std::vector<SurfaceTile> ReconstructSurface(const std::vector<Eigen::Vector3f>& points,
                                            const std::vector<Eigen::Vector3f>& viewpoints,
                                            const SurfaceMeshSettings& settings) {
  std::vector<SurfaceTile> tiles;
  if (points.size() < 10 || viewpoints.empty()) return tiles;
  // Work in a frame centred on the data: float precision over kilometres.
  const Eigen::Vector3d origin = points.front().cast<double>();
  const double h = settings.cell_m;
  const Eigen::Vector3d snap =
      (origin / settings.tile_m).array().floor().matrix() * settings.tile_m;
  std::vector<Eigen::Vector3f> local;
  local.reserve(points.size());
  for (const auto& p : points) local.push_back((p.cast<double>() - snap).cast<float>());
  const unsigned threads = std::max(1u, settings.threads);
  std::vector<Eigen::Vector3f> views;
  views.reserve(viewpoints.size());
  for (const auto& v : viewpoints) views.push_back((v.cast<double>() - snap).cast<float>());
  std::vector<Eigen::Vector3f> cloud, cloud_normals;
  OrientedCloud(local, views, settings, threads, cloud, cloud_normals);
  if (cloud.size() < 10) return tiles;
  const int per_tile = static_cast<int>(std::lround(settings.tile_m / h));
  const TileCells cells_by_tile = ActiveCells(cloud, h, per_tile, threads);
  const KdTree3f tree(cloud);
  const Eigen::Vector3i tile_offset = (snap / settings.tile_m).array().round().cast<int>();
  // Tiles are independent: dealt out to the threads, kept in the map's order.
  std::vector<const TileCells::value_type*> work;
  for (const auto& entry : cells_by_tile) work.push_back(&entry);
  std::vector<SurfaceTile> built(work.size());
  ParallelFor(threads, [&](unsigned t) {
    Field field(cloud, cloud_normals, tree, settings);
    for (std::size_t w = t; w < work.size(); w += threads) {
      built[w] = BuildTile(work[w]->first, work[w]->second, field, settings, snap, tile_offset);
    }
  });
  for (SurfaceTile& tile : built) {
    if (!tile.triangles.empty()) tiles.push_back(std::move(tile));
  }
  return tiles;
}

void WriteTilePly(const SurfaceTile& tile, const std::filesystem::path& path) {
  // A tile's vertex numbers in 16 bits when they fit (a 10 m tile's always do).
  const bool short_indices = tile.vertices.size() <= 65536;
  std::string out =
      "ply\nformat binary_little_endian 1.0\ncomment pipeslam surface tile\nelement vertex " +
      std::to_string(tile.vertices.size()) +
      "\nproperty float x\nproperty float y\nproperty float z\nelement face " +
      std::to_string(tile.triangles.size()) + "\nproperty list uchar " +
      (short_indices ? "ushort" : "uint") + " vertex_indices\nend_header\n";
  for (const auto& v : tile.vertices) out.append(reinterpret_cast<const char*>(v.data()), 12);
  for (const auto& t : tile.triangles) {
    out.push_back(3);
    if (short_indices) {
      for (const std::uint32_t k : t) {
        const auto s = static_cast<std::uint16_t>(k);
        out.append(reinterpret_cast<const char*>(&s), 2);
      }
    } else {
      out.append(reinterpret_cast<const char*>(t.data()), 12);
    }
  }
  if (path.has_parent_path()) std::filesystem::create_directories(path.parent_path());
  WriteFileAtomically(path, out);
}

}  // namespace pipeslam
