// CAD import: meshes of known networks, generated here from world files by the simulator's own
// mesher and written as binary STL in metres, millimetres and inches, z-up and y-up; the
// extracted network must match the world's nodes within 1 cm and its length within 1 %.
// Malformed files are refused with the file and the reason.
#include <gtest/gtest.h>

#include <cstdlib>
#include <cstring>
#include <optional>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "cad/cad_mesh.h"
#include "cad/network_extraction.h"
#include "geometry/world_geometry.h"
#include "world/world_loader.h"

namespace pipeslam {
namespace {

const std::filesystem::path kDir = std::filesystem::temp_directory_path() / "pipeslam_cad_test";

std::string WorldYaml(const std::string& nodes, const std::string& pipes, const std::string& via) {
  return "format: pipeslam-world/1\nname: cad-test\nkind: pipes\ninner_diameter_m: 0.5\nbend_radius_m: 1.0\n"
         "nodes:\n" + nodes + "pipes:\n" + pipes + "routes:\n  - {name: main, via: [" + via + "]}\n";
}

void WriteStl(TriangleMesh mesh, const std::filesystem::path& path, double units_per_metre, bool y_up) {
  std::filesystem::create_directories(path.parent_path());
  for (auto& p : mesh.vertices) p = units_per_metre * (y_up ? Eigen::Vector3d(p.x(), p.z(), -p.y()) : p);
  WriteBinaryStl(mesh, path);
}

struct Case {
  std::string name, yaml;
  int openings, bends, tees, four_ways;
};

const std::vector<Case>& Cases() {
  static const std::vector<Case> cases = {
      {"straight", WorldYaml("  - {id: A, type: opening, at: [0, 0, 0]}\n  - {id: B, type: opening, at: [6, 0, 0]}\n",
                         "  - [A, B]\n", "A, B"), 2, 0, 0, 0},
      {"bend", WorldYaml("  - {id: A, type: opening, at: [0, 0, 0]}\n  - {id: K, type: bend, at: [5, 0, 0]}\n"
                     "  - {id: B, type: opening, at: [5, 4, 0]}\n", "  - [A, K]\n  - [K, B]\n", "A, K, B"), 2, 1, 0, 0},
      {"tee", WorldYaml("  - {id: A, type: opening, at: [0, 0, 0]}\n  - {id: T, type: tee, at: [4, 0, 0]}\n"
                    "  - {id: B, type: opening, at: [8, 0, 0]}\n  - {id: C, type: opening, at: [4, 3, 0]}\n",
                    "  - [A, T]\n  - [T, B]\n  - [T, C]\n", "A, T, B"), 3, 0, 1, 0},
      {"four-way", WorldYaml("  - {id: A, type: opening, at: [0, 0, 0]}\n  - {id: X, type: four-way, at: [4, 0, 0]}\n"
                         "  - {id: B, type: opening, at: [8, 0, 0]}\n  - {id: C, type: opening, at: [4, 3, 0]}\n"
                         "  - {id: D, type: opening, at: [4, -3, 0]}\n",
                         "  - [A, X]\n  - [X, B]\n  - [X, C]\n  - [X, D]\n", "A, X, B"), 4, 0, 0, 1}};
  return cases;
}

struct Unit {
  std::string name;
  double units_per_metre;
  bool y_up;
};

class CadImport : public ::testing::TestWithParam<std::tuple<int, int>> {};

TEST_P(CadImport, ExtractsTheNetworkItWasMadeFrom) {
  const Case& c = Cases()[static_cast<std::size_t>(std::get<0>(GetParam()))];
  const std::vector<Unit> units = {{"m", 1.0, false}, {"mm", 1000.0, false}, {"inch", 1.0 / 0.0254, true}};
  const Unit& u = units[static_cast<std::size_t>(std::get<1>(GetParam()))];
  const World world = LoadWorldText(c.yaml, c.name);
  const WorldGeometry geometry = WorldGeometry::Build(world);
  const auto file = kDir / (c.name + "_" + u.name + ".stl");
  WriteStl(geometry.mesh, file, u.units_per_metre, u.y_up);
  CadImportOptions options;
  options.metres_per_unit = 1.0 / u.units_per_metre;
  options.up = u.y_up ? UpAxis::kY : UpAxis::kZ;
  const CadMesh cad = LoadCadMesh(file, options);
  const ExtractedNetwork net = ExtractPipeNetwork(cad.mesh);
  EXPECT_NEAR(net.bore_diameter_m, 0.5, 0.02);
  std::map<std::string, int> types;
  for (const auto& n : net.nodes) ++types[n.type];
  EXPECT_EQ(types["opening"], c.openings) << c.name << " " << u.name;
  EXPECT_EQ(types["bend"], c.bends) << c.name << " " << u.name;
  EXPECT_EQ(types["tee"], c.tees) << c.name << " " << u.name;
  EXPECT_EQ(types["four-way"], c.four_ways) << c.name << " " << u.name;
  // Every node of the world has an extracted node of its type within 1 cm.
  for (const NetworkNode& truth : world.network.nodes) {
    double best = 1e9;
    for (const auto& n : net.nodes) {
      if (n.type == NodeTypeName(truth.type)) best = std::min(best, (n.world_p - truth.world_p).norm());
    }
    EXPECT_LT(best, 0.01) << c.name << " " << u.name << ": node " << truth.id;
  }
  double length = 0.0;
  for (const NetworkPipe& p : world.network.pipes) {
    length += (world.network.nodes[p.to].world_p - world.network.nodes[p.from].world_p).norm();
  }
  EXPECT_NEAR(net.centreline_length_m, length, 0.01 * length) << c.name << " " << u.name;
  for (const auto& p : net.pipes) EXPECT_NEAR(p.inner_diameter_m, 0.5, 0.02) << c.name;
}

INSTANTIATE_TEST_SUITE_P(Networks, CadImport, ::testing::Combine(::testing::Range(0, 4), ::testing::Range(0, 3)));

// The same network from every format the importer promises (assimp reads all but binary
// STL), each in its own convention: STL and PLY z-up, OBJ and glTF y-up; the glTF in two
// meshes under two translated nodes.
std::string Base64(const std::string& bytes) {
  static const char* k = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  for (std::size_t i = 0; i < bytes.size(); i += 3) {
    const std::uint32_t n = (static_cast<std::uint8_t>(bytes[i]) << 16) |
                            (i + 1 < bytes.size() ? static_cast<std::uint8_t>(bytes[i + 1]) << 8 : 0) |
                            (i + 2 < bytes.size() ? static_cast<std::uint8_t>(bytes[i + 2]) : 0);
    out += k[(n >> 18) & 63];
    out += k[(n >> 12) & 63];
    out += i + 1 < bytes.size() ? k[(n >> 6) & 63] : '=';
    out += i + 2 < bytes.size() ? k[n & 63] : '=';
  }
  return out;
}

void WriteFormat(const TriangleMesh& mesh, const std::filesystem::path& path) {
  const std::string ext = path.extension().string();
  const bool y_up = ext == ".obj" || ext == ".gltf";
  auto at = [&](int v) {
    const Eigen::Vector3d& p = mesh.vertices[static_cast<std::size_t>(v)];
    return y_up ? Eigen::Vector3d(p.x(), p.z(), -p.y()) : p;
  };
  std::ofstream out(path, std::ios::binary);
  out.precision(9);
  if (ext == ".stl") {
    out << "solid pipe\n";
    for (const auto& t : mesh.triangles) {
      out << "facet normal 0 0 0\nouter loop\n";
      for (int k = 0; k < 3; ++k) out << "vertex " << at(t[k]).x() << " " << at(t[k]).y() << " " << at(t[k]).z() << "\n";
      out << "endloop\nendfacet\n";
    }
    out << "endsolid pipe\n";
  } else if (ext == ".obj") {
    for (std::size_t i = 0; i < mesh.vertices.size(); ++i) {
      const Eigen::Vector3d p = at(static_cast<int>(i));
      out << "v " << p.x() << " " << p.y() << " " << p.z() << "\n";
    }
    for (const auto& t : mesh.triangles) out << "f " << t[0] + 1 << " " << t[1] + 1 << " " << t[2] + 1 << "\n";
  } else if (ext == ".ply") {
    out << "ply\nformat ascii 1.0\nelement vertex " << mesh.vertices.size()
        << "\nproperty float x\nproperty float y\nproperty float z\nelement face " << mesh.triangles.size()
        << "\nproperty list uchar int vertex_indices\nend_header\n";
    for (std::size_t i = 0; i < mesh.vertices.size(); ++i) {
      const Eigen::Vector3d p = at(static_cast<int>(i));
      out << p.x() << " " << p.y() << " " << p.z() << "\n";
    }
    for (const auto& t : mesh.triangles) out << "3 " << t[0] << " " << t[1] << " " << t[2] << "\n";
  } else if (ext == ".gltf") {
    // Two meshes in two nodes, each node translated: the triangles split in halves, each half's
    // vertices stored relative to its node, so only a reader that applies the node transforms
    // puts the pipe back where it was.
    const Eigen::Vector3f offsets[2] = {{1.5f, 0.25f, 2.0f}, {-3.0f, 1.0f, 0.5f}};  // glTF axes
    std::string bytes, views, accessors, meshes, nodes;
    const std::size_t half = mesh.triangles.size() / 2;
    for (int part = 0; part < 2; ++part) {
      const std::size_t pos_offset = bytes.size();
      Eigen::Vector3f lo = Eigen::Vector3f::Constant(1e30f), hi = -lo;
      for (std::size_t i = 0; i < mesh.vertices.size(); ++i) {
        const Eigen::Vector3f p = at(static_cast<int>(i)).cast<float>() - offsets[part];
        lo = lo.cwiseMin(p), hi = hi.cwiseMax(p);
        bytes.append(reinterpret_cast<const char*>(p.data()), 12);
      }
      const std::size_t idx_offset = bytes.size();
      const std::size_t t0 = part == 0 ? 0 : half, t1 = part == 0 ? half : mesh.triangles.size();
      for (std::size_t t = t0; t < t1; ++t) {
        for (int k = 0; k < 3; ++k) {
          const std::uint32_t v = static_cast<std::uint32_t>(mesh.triangles[t][k]);
          bytes.append(reinterpret_cast<const char*>(&v), 4);
        }
      }
      std::ostringstream v, a, m, n;
      v << (part ? "," : "") << R"({"buffer":0,"byteOffset":)" << pos_offset << R"(,"byteLength":)" << idx_offset - pos_offset
        << R"(},{"buffer":0,"byteOffset":)" << idx_offset << R"(,"byteLength":)" << bytes.size() - idx_offset << "}";
      a.precision(9);
      a << (part ? "," : "") << R"({"bufferView":)" << 2 * part << R"(,"componentType":5126,"count":)" << mesh.vertices.size()
        << R"(,"type":"VEC3","min":[)" << lo.x() << "," << lo.y() << "," << lo.z() << "],\"max\":[" << hi.x() << ","
        << hi.y() << "," << hi.z() << "]}," << R"({"bufferView":)" << 2 * part + 1 << R"(,"componentType":5125,"count":)"
        << 3 * (t1 - t0) << R"(,"type":"SCALAR"})";
      m << (part ? "," : "") << R"({"primitives":[{"attributes":{"POSITION":)" << 2 * part << R"(},"indices":)" << 2 * part + 1 << "}]}";
      n.precision(9);
      n << (part ? "," : "") << R"({"mesh":)" << part << R"(,"translation":[)" << offsets[part].x() << "," << offsets[part].y()
        << "," << offsets[part].z() << "]}";
      views += v.str(), accessors += a.str(), meshes += m.str(), nodes += n.str();
    }
    out << R"({"asset":{"version":"2.0"},"scene":0,"scenes":[{"nodes":[0,1]}],"nodes":[)" << nodes << "],"
        << R"("meshes":[)" << meshes << "],"
        << R"("buffers":[{"byteLength":)" << bytes.size() << R"(,"uri":"data:application/octet-stream;base64,)"
        << Base64(bytes) << R"("}],)"
        << R"("bufferViews":[)" << views << "]," << R"("accessors":[)" << accessors << "]}";
  }
}

TEST(CadImportFormats, EveryFormatGivesTheSameNetwork) {
  const Case& c = Cases()[1];  // the bend
  const World world = LoadWorldText(c.yaml, c.name);
  const TriangleMesh mesh = WorldGeometry::Build(world).mesh;
  std::filesystem::create_directories(kDir);
  for (const std::string ext : {".stl", ".obj", ".ply", ".gltf"}) {
    const auto file = kDir / ("bend_ascii" + ext);
    WriteFormat(mesh, file);
    const CadMesh cad = LoadCadMesh(file, {});
    EXPECT_EQ(cad.mesh.triangles.size(), mesh.triangles.size()) << ext;
    const ExtractedNetwork net = ExtractPipeNetwork(cad.mesh);
    ASSERT_EQ(net.nodes.size(), 3u) << ext;
    for (const NetworkNode& truth : world.network.nodes) {
      double best = 1e9;
      for (const auto& n : net.nodes) {
        if (n.type == NodeTypeName(truth.type)) best = std::min(best, (n.world_p - truth.world_p).norm());
      }
      EXPECT_LT(best, 0.01) << ext << ": node " << truth.id;
    }
  }
}

// The real models live beside the repository (../shared/cad, see its SOURCES.md), not in it.
std::optional<std::filesystem::path> RealModel(const std::string& name) {
  std::vector<std::filesystem::path> places;
  if (const char* dir = std::getenv("PIPESLAM_CAD_DIR")) places.emplace_back(dir);
  places.push_back(std::filesystem::path(PIPESLAM_SOURCE_DIR) / "../shared/cad");
  places.push_back("/work/shared/cad");
  for (const auto& p : places) {
    if (std::filesystem::exists(p / name)) return p / name;
  }
  return std::nullopt;
}

TEST(CadImportReal, Pipes22IsAUOfThreeStraightsWithTwoBends) {
  const auto file = RealModel("pipes22.stl");
  if (!file) GTEST_SKIP() << "pipes22.stl not found (set PIPESLAM_CAD_DIR to the shared cad folder)";
  const CadMesh cad = LoadCadMesh(*file, {});
  EXPECT_EQ(cad.mesh.triangles.size(), 29376u);  // SOURCES.md
  const ExtractedNetwork net = ExtractPipeNetwork(cad.mesh);
  std::map<std::string, int> types;
  for (const auto& n : net.nodes) ++types[n.type];
  EXPECT_EQ(types["opening"], 2);
  EXPECT_EQ(types["bend"], 2);
  EXPECT_EQ(net.pipes.size(), 3u);
  for (const auto& p : net.pipes) EXPECT_NEAR(p.inner_diameter_m, 0.400, 0.005);  // SOURCES.md: 400 mm
}

TEST(CadImportReal, T114AIsOneVaultedStraight) {
  const auto file = RealModel("T114A_straight_5m.dae");
  if (!file) GTEST_SKIP() << "T114A_straight_5m.dae not found (set PIPESLAM_CAD_DIR to the shared cad folder)";
  const CadMesh cad = LoadCadMesh(*file, {});
  const ExtractedNetwork net = ExtractPipeNetwork(cad.mesh);
  // SketchUp wrote every face once per side.
  EXPECT_EQ(net.two_sided_triangles, cad.mesh.triangles.size());
  ASSERT_EQ(net.nodes.size(), 2u);
  EXPECT_EQ(net.nodes[0].type, "opening");
  EXPECT_EQ(net.nodes[1].type, "opening");
  ASSERT_EQ(net.pipes.size(), 1u);
  EXPECT_NEAR(net.centreline_length_m, 5.0, 0.05);  // SOURCES.md: a 5 m straight
  const ExtractedPipe& p = net.pipes[0];
  EXPECT_FALSE(p.circular);
  EXPECT_NEAR(p.width_m, 0.90, 0.03);   // SOURCES.md: 0.90 m wide
  EXPECT_NEAR(p.height_m, 1.60, 0.03);  // and 1.60 m high
  // The floor (the gutter's bottom, the model's z = 0) below the centreline.
  EXPECT_NEAR(net.nodes[0].world_p.z() - p.floor_below_axis_m, 0.0, 0.02);
}

// A walk-in sewer's profile: vertical walls to 1.15 m, a semicircular vault of 0.45 m on top,
// a flat floor; 0.9 m x 1.6 m. Extruded `length` along `axis` (horizontal), open at both ends.
TriangleMesh VaultMesh(const Eigen::Vector3d& start, const Eigen::Vector3d& axis, double length, bool two_sided) {
  std::vector<Eigen::Vector2d> profile;  // (across, up), counter-clockwise seen along +axis
  const int wall = 12, arc = 24, floor = 10;
  for (int i = 0; i < floor; ++i) profile.push_back({-0.45 + 0.9 * i / floor, 0.0});
  for (int i = 0; i < wall; ++i) profile.push_back({0.45, 1.15 * i / wall});
  for (int i = 0; i < arc; ++i) {
    const double a = M_PI * i / arc;
    profile.push_back({0.45 * std::cos(a), 1.15 + 0.45 * std::sin(a)});
  }
  for (int i = 0; i < wall; ++i) profile.push_back({-0.45, 1.15 - 1.15 * i / wall});
  const Eigen::Vector3d t = axis.normalized(), up = Eigen::Vector3d::UnitZ(), left = up.cross(t);
  TriangleMesh m;
  const int rings = 40, n = static_cast<int>(profile.size());
  for (int r = 0; r <= rings; ++r) {
    for (const auto& q : profile) m.AddVertex(start + length * r / rings * t - q.x() * left + q.y() * up);
  }
  for (int r = 0; r < rings; ++r) {
    for (int i = 0; i < n; ++i) {
      const int a = r * n + i, b = r * n + (i + 1) % n, c = a + n, d = b + n;
      // Normals into the bore.
      m.triangles.push_back({a, c, b});
      m.triangles.push_back({b, c, d});
      if (two_sided) {
        m.triangles.push_back({a, b, c});
        m.triangles.push_back({b, d, c});
      }
    }
  }
  return m;
}

TEST(CadImportProfile, VaultIsOneStraightWithItsProfileOneOrTwoSided) {
  const Eigen::Vector3d start(2.0, -1.0, 0.5), axis(std::cos(0.5), std::sin(0.5), 0.0);
  for (const bool two_sided : {false, true}) {
    const TriangleMesh mesh = VaultMesh(start, axis, 6.0, two_sided);
    const auto file = kDir / (two_sided ? "vault_two_sided.stl" : "vault.stl");
    WriteStl(mesh, file, 1.0, false);
    const ExtractedNetwork net = ExtractPipeNetwork(LoadCadMesh(file, {}).mesh);
    const std::string what = two_sided ? "two-sided" : "one-sided";
    EXPECT_EQ(net.two_sided_triangles, two_sided ? mesh.triangles.size() : 0u) << what;
    ASSERT_EQ(net.nodes.size(), 2u) << what;
    ASSERT_EQ(net.pipes.size(), 1u) << what;
    EXPECT_NEAR(net.centreline_length_m, 6.0, 0.06) << what;
    const ExtractedPipe& p = net.pipes[0];
    EXPECT_FALSE(p.circular) << what;
    EXPECT_NEAR(p.width_m, 0.90, 0.02) << what;
    EXPECT_NEAR(p.height_m, 1.60, 0.02) << what;
    for (const auto& node : net.nodes) {
      EXPECT_EQ(node.type, "opening");
      // On the axis line, and the floor found at z = 0.5.
      const Eigen::Vector3d w = node.world_p - start;
      EXPECT_LT((w - w.dot(axis) * axis).head<2>().norm(), 0.01) << what;
      EXPECT_NEAR(node.world_p.z() - p.floor_below_axis_m, 0.5, 0.01) << what;
    }
  }
}

void ExpectRefused(const std::string& name, const std::string& bytes, const std::string& reason) {
  const auto file = kDir / name;
  std::filesystem::create_directories(kDir);
  std::ofstream(file, std::ios::binary) << bytes;
  try {
    LoadCadMesh(file, {});
    FAIL() << name << " was accepted";
  } catch (const std::runtime_error& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find(file.string() + ": "), std::string::npos) << what;
    EXPECT_NE(what.find(reason), std::string::npos) << name << ": " << what;
  }
}

TEST(CadImportRefusals, BrokenFilesGetTheReason) {
  ExpectRefused("empty.stl", "", "empty file");
  const char garbage[] = "\x01\x02\x03 not a mesh at all \xff\xfe";
  ExpectRefused("garbage.obj", std::string(garbage, sizeof(garbage) - 1), "");
  // A binary STL cut short.
  std::string stl(80, ' ');
  const std::uint32_t n = 1000;
  stl.append(reinterpret_cast<const char*>(&n), 4);
  stl.append(50 * 10, '\0');
  ExpectRefused("truncated.stl", stl, "truncated");
  // Zero area: every triangle collapsed to a point.
  std::string flat(80, ' ');
  const std::uint32_t one = 1;
  flat.append(reinterpret_cast<const char*>(&one), 4);
  flat.append(50, '\0');
  ExpectRefused("zero_area.stl", flat, "");
  // Absurd scale: a 2 km pipe read as millimetres is 2 mm.
  const World world = LoadWorldText(Cases()[0].yaml, "s");
  WriteStl(WorldGeometry::Build(world).mesh, kDir / "tiny.stl", 0.001, false);
  try {
    LoadCadMesh(kDir / "tiny.stl", {});
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("absurd size"), std::string::npos) << e.what();
  }
  EXPECT_THROW(LoadCadMesh(kDir / "missing.stl", {}), std::runtime_error);
  // Found by the fuzz target: assimp's PLY reader hung on a header without end_header.
  ExpectRefused("no_end_header.ply",
                "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
                "element face 1\nproperty list uchar int vertex_indices\nand_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 4\n",
                "no end_header");
  ExpectRefused("no_x.ply",
                "ply\nformat ascii 1.0\nelement vertex 3\nproperty float  y\nproperty float z\nelement face 1\n"
                "property list uchar int vertex_indices\nend_header\n1 0 0\n1 0 0\n0 1 0\n3 0 1 2\n",
                "no vertex element with x, y and z");
  // The two 120-byte uploads that crashed assimp's post-processing (SIGSEGV): a face index out
  // of range, and a binary face list of 255 indices; refused here, before assimp, in-process.
  ExpectRefused("face_index.ply",
                "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
                "element face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 99999\n",
                "PLY face 0 names vertex 99999 of 3");
  std::string list255 =
      "ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
      "property float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n";
  const float corners[9] = {0, 0, 0, 1, 0, 0, 0, 1, 0};
  list255.append(reinterpret_cast<const char*>(corners), sizeof(corners));
  list255.push_back(static_cast<char>(255));
  list255.append(12, '\0');
  ExpectRefused("list_255.ply", list255, "lists 255 vertex_indices");
  ExpectRefused("short_body.ply",
                "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
                "element face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n",
                "PLY body ends before the header's elements do");
  // Declared sizes bounded by the file's: a 22-byte GLB declaring a 4 GB chunk, an OBJ face of
  // 1.2 M corners (4.3 GB and 67 s in assimp before).
  std::string glb("glTF", 4);
  const std::uint32_t glb_head[4] = {2u, 22u, 0xFFFFFFF0u, 0x4E4F534Au};
  glb.append(reinterpret_cast<const char*>(glb_head), sizeof(glb_head));
  glb.append(2, '\0');
  ExpectRefused("declares_4gb.glb", glb, "declares 4294967280 bytes, more than the file holds");
  std::string obj = "v 0 0 0\nv 1 0 0\nv 0 1 0\nf";
  for (int i = 0; i < 400000; ++i) obj += " 1 2 3";
  ExpectRefused("huge_face.obj", obj + "\n", "line 4: a face of 1200000 corners");
}

}  // namespace
}  // namespace pipeslam
