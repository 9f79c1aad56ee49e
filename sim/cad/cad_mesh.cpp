#include "cad/cad_mesh.h"

#include <assimp/DefaultIOSystem.h>
#include <assimp/postprocess.h>
#include <assimp/scene.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <assimp/Importer.hpp>
#include <atomic>
#include <cctype>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <iterator>
#include <set>
#include <sstream>
#include <stdexcept>
#include <unordered_map>
#include <vector>

#include "io/ply_header.h"

namespace pipeslam {
namespace {

// A PLY body checked against its header before assimp reads it: assimp 5.2 crashes (SIGSEGV in
// its post-processing) on a face index beyond the vertex count and on a binary face list of 255
// indices. Every face must list 3 to kMaxPlyFaceVertices indices, each naming a vertex, and the
// body must hold what the header declares. Elements other than vertex and face are walked over.
constexpr int kMaxPlyFaceVertices = 64;

// One binary scalar as a double (integers exactly up to 2^53).
double PlyBinaryValue(const char* at, const std::string& type, bool big_endian) {
  const int n = PlyTypeSize(type);
  unsigned char b[8];
  std::memcpy(b, at, n);
  if (big_endian) std::reverse(b, b + n);
  if (type == "char" || type == "int8") return static_cast<std::int8_t>(b[0]);
  if (type == "uchar" || type == "uint8") return b[0];
  if (type == "short" || type == "int16") { std::int16_t v; std::memcpy(&v, b, 2); return v; }
  if (type == "ushort" || type == "uint16") { std::uint16_t v; std::memcpy(&v, b, 2); return v; }
  if (type == "int" || type == "int32") { std::int32_t v; std::memcpy(&v, b, 4); return v; }
  if (type == "uint" || type == "uint32") { std::uint32_t v; std::memcpy(&v, b, 4); return v; }
  if (type == "float" || type == "float32") { float v; std::memcpy(&v, b, 4); return v; }
  double v;
  std::memcpy(&v, b, 8);
  return v;
}

void CheckPlyBody(const std::string& where, const std::string& data, std::size_t body_at,
                  const std::string& format, const std::vector<PlyElement>& elements) {
  std::uint64_t vertices = 0;
  for (const PlyElement& e : elements) {
    if (e.name == "vertex") vertices = e.count;
  }
  const bool ascii = format == "ascii";
  const bool big_endian = format == "binary_big_endian";
  if (!ascii && !big_endian && format != "binary_little_endian") {
    throw std::runtime_error(where + "PLY format '" + format + "' is not ascii or binary");
  }
  std::size_t at = body_at;
  std::istringstream words;
  if (ascii) words.str(data.substr(body_at));
  auto next = [&](const std::string& type) -> double {
    if (ascii) {
      double v;
      if (!(words >> v)) throw std::runtime_error(where + "PLY body ends before the header's elements do");
      return v;
    }
    const int n = PlyTypeSize(type);
    if (at + n > data.size()) throw std::runtime_error(where + "PLY body ends before the header's elements do");
    const double v = PlyBinaryValue(data.data() + at, type, big_endian);
    at += n;
    return v;
  };
  for (const PlyElement& e : elements) {
    // Each record takes at least a byte (binary) or two characters (ASCII): a count beyond that
    // is refused before anything is walked.
    if (e.count > data.size()) {
      throw std::runtime_error(where + "PLY element '" + e.name + "' declares " + std::to_string(e.count) +
                               " records, more than the file's " + std::to_string(data.size()) + " bytes can hold");
    }
    const bool face = e.name == "face";
    for (std::uint64_t r = 0; r < e.count; ++r) {
      for (const PlyProperty& p : e.properties) {
        if (p.count_type.empty()) {
          next(p.type);
          continue;
        }
        const double count = next(p.count_type);
        const bool indices = face && (p.name == "vertex_indices" || p.name == "vertex_index");
        if (count < 0 || count != std::floor(count) || (indices && (count < 3 || count > kMaxPlyFaceVertices))) {
          throw std::runtime_error(where + "PLY " + e.name + " " + std::to_string(r) + " lists " +
                                   std::to_string(static_cast<long long>(count)) + " " + p.name +
                                   (indices ? " (a face has 3 to " + std::to_string(kMaxPlyFaceVertices) + ")" : ""));
        }
        for (int k = 0; k < static_cast<int>(count); ++k) {
          const double v = next(p.type);
          if (indices && (v < 0 || v >= static_cast<double>(vertices) || v != std::floor(v))) {
            throw std::runtime_error(where + "PLY face " + std::to_string(r) + " names vertex " +
                                     std::to_string(static_cast<long long>(v)) + " of " + std::to_string(vertices));
          }
        }
      }
    }
  }
}

// What assimp may open: the model and files in its own folder (or below). A glTF buffer, an OBJ
// material library or a Collada image naming "../../../secret.bin" or "/etc/passwd" is not
// there, whether or not such a file exists: the same answer for both, so a model cannot probe
// the machine's files.
class ConfinedIOSystem : public Assimp::DefaultIOSystem {
 public:
  explicit ConfinedIOSystem(const std::filesystem::path& folder) {
    std::error_code ec;
    folder_ = std::filesystem::weakly_canonical(folder, ec);
    if (ec) folder_ = folder;
  }
  bool Exists(const char* file) const override { return Allowed(file) && DefaultIOSystem::Exists(file); }
  Assimp::IOStream* Open(const char* file, const char* mode) override {
    if (!Allowed(file) || std::string(mode).find_first_of("wa+") != std::string::npos) return nullptr;
    return DefaultIOSystem::Open(file, mode);
  }

 private:
  bool Allowed(const char* file) const {
    if (!file || !*file) return false;
    std::error_code ec;
    const auto full = std::filesystem::weakly_canonical(std::filesystem::path(file), ec);
    if (ec) return false;
    const auto [a, b] = std::mismatch(folder_.begin(), folder_.end(), full.begin(), full.end());
    return a == folder_.end();
  }
  std::filesystem::path folder_;
};

}  // namespace


std::optional<double> ParseUnit(const std::string& name) {
  if (name == "m") return 1.0;
  if (name == "mm") return 0.001;
  if (name == "cm") return 0.01;
  if (name == "inch" || name == "in") return 0.0254;
  if (name == "ft") return 0.3048;
  return std::nullopt;
}

std::optional<UpAxis> ParseUpAxis(const std::string& name) {
  if (name == "z") return UpAxis::kZ;
  if (name == "y") return UpAxis::kY;
  return std::nullopt;
}

namespace {

// A binary STL states its triangle count: a shorter file is truncated, which assimp would
// otherwise read as a smaller mesh. True for a binary STL (its size checked), false for an
// ASCII one.
bool CheckBinaryStl(const std::filesystem::path& file, std::uintmax_t bytes,
                    const std::string& where) {
  bool binary_stl = false;
  if (bytes < 84) return false;
  std::ifstream in(file, std::ios::binary);
  char header[84];
  in.read(header, 84);
  const bool ascii =
      std::string(header, 5) == "solid" && std::string(header, 84).find('\0') == std::string::npos;
  if (!ascii) {
    binary_stl = true;
    std::uint32_t count = 0;
    std::memcpy(&count, header + 80, 4);
    if (84ull + 50ull * count != bytes) {
      throw std::runtime_error(where + "binary STL says " + std::to_string(count) + " triangles (" +
                               std::to_string(84ull + 50ull * count) + " bytes) but the file has " +
                               std::to_string(bytes) + " bytes: truncated or not an STL");
    }
  }
  return binary_stl;
}

// assimp 5.2's PLY reader hangs on a header without end_header and aborts the process on one
// whose vertices lack x, y or z (both found by the fuzz target, tests/fuzz): check the header
// first.
void CheckPlyFile(const std::filesystem::path& file, const std::string& where) {
  std::ifstream in(file, std::ios::binary);
  const std::string data((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const PlyHeader header = ParsePlyHeader(data.substr(0, kPlyHeaderLimit), where);
  bool has_vertex = false;
  std::set<std::string> vertex_properties;
  for (const PlyElement& e : header.elements) {
    if (e.name != "vertex") continue;
    has_vertex = true;
    for (const PlyProperty& p : e.properties) {
      if (!p.count_type.empty())
        throw std::runtime_error(where + "PLY vertex element has a list property");
      vertex_properties.insert(p.name);
    }
  }
  if (!has_vertex || !vertex_properties.count("x") || !vertex_properties.count("y") ||
      !vertex_properties.count("z")) {
    throw std::runtime_error(where + "PLY header declares no vertex element with x, y and z");
  }
  CheckPlyBody(where, data, header.body_offset, header.format, header.elements);
}

// Sizes a file declares are bounded by its real size before assimp allocates for them: else a
// GLB of a few bytes that declares a chunk of gigabytes has assimp allocate the gigabytes
// before it is refused.
void CheckGlbChunks(const std::filesystem::path& file, std::uintmax_t bytes,
                    const std::string& where) {
  std::ifstream in(file, std::ios::binary);
  std::uint32_t header[3] = {0, 0, 0};
  in.read(reinterpret_cast<char*>(header), sizeof(header));
  if (in.gcount() != sizeof(header) || header[0] != 0x46546C67u)
    throw std::runtime_error(where + "not a GLB file (no 'glTF' magic)");
  if (header[2] != bytes) {
    throw std::runtime_error(where + "GLB header says " + std::to_string(header[2]) +
                             " bytes but the file has " + std::to_string(bytes));
  }
  std::uint64_t at = 12;
  while (at + 8 <= bytes) {
    std::uint32_t chunk[2] = {0, 0};
    in.seekg(static_cast<std::streamoff>(at));
    in.read(reinterpret_cast<char*>(chunk), sizeof(chunk));
    if (in.gcount() != sizeof(chunk)) break;
    if (chunk[0] > bytes - at - 8) {
      throw std::runtime_error(where + "GLB chunk at byte " + std::to_string(at) + " declares " +
                               std::to_string(chunk[0]) + " bytes, more than the file holds");
    }
    at += 8ull + chunk[0];
  }
}

// An OBJ face is a polygon: 10^6 corners in one took assimp 67 s. No pipe model has faces of
// more than a few hundred.
void CheckObjFaces(const std::filesystem::path& file, const std::string& where) {
  std::ifstream in(file, std::ios::binary);
  std::string line;
  long line_no = 0;
  while (std::getline(in, line)) {
    ++line_no;
    if (line.size() < 2 || line[0] != 'f' || (line[1] != ' ' && line[1] != '\t')) continue;
    long corners = 0;
    bool in_word = false;
    for (const char c : line) {
      const bool space = c == ' ' || c == '\t' || c == '\r';
      corners += !space && !in_word;
      in_word = !space;
    }
    if (corners - 1 > 1000) {
      throw std::runtime_error(where + "line " + std::to_string(line_no) + ": a face of " +
                               std::to_string(corners - 1) + " corners (at most 1000)");
    }
  }
}

// Our own reader for binary STL, the big models' format: assimp's takes 5 s and a gigabyte for
// 2 M triangles. Corners with identical coordinates (the same float bits) are one vertex.
void ReadBinaryStl(const std::filesystem::path& file, std::uintmax_t bytes,
                   const std::string& where, std::vector<Eigen::Vector3d>& raw,
                   std::vector<Eigen::Vector3i>& faces) {
  std::ifstream in(file, std::ios::binary);
  in.seekg(84);
  const std::size_t count = (bytes - 84) / 50;
  struct Bits {
    std::size_t operator()(const std::array<std::uint32_t, 3>& b) const {
      return (static_cast<std::size_t>(b[0]) * 0x9E3779B97F4A7C15ull) ^
             (static_cast<std::size_t>(b[1]) * 0xC2B2AE3D27D4EB4Full) ^ b[2];
    }
  };
  std::unordered_map<std::array<std::uint32_t, 3>, int, Bits> index_of;
  std::vector<std::array<float, 3>> corners;
  index_of.reserve(count);
  std::vector<char> block(50 * 4096);
  for (std::size_t done = 0; done < count;) {
    const std::size_t n = std::min<std::size_t>(4096, count - done);
    in.read(block.data(), static_cast<std::streamsize>(50 * n));
    if (!in) throw std::runtime_error(where + "read failed at triangle " + std::to_string(done));
    for (std::size_t k = 0; k < n; ++k) {
      int index[3];
      for (int v = 0; v < 3; ++v) {
        std::array<std::uint32_t, 3> bits;
        std::memcpy(bits.data(), block.data() + 50 * k + 12 + 12 * v, 12);
        const auto [it, fresh] = index_of.try_emplace(bits, static_cast<int>(corners.size()));
        if (fresh) {
          std::array<float, 3> c;
          std::memcpy(c.data(), bits.data(), 12);
          corners.push_back(c);
        }
        index[v] = it->second;
      }
      if (index[0] != index[1] && index[1] != index[2] && index[0] != index[2])
        faces.emplace_back(index[0], index[1], index[2]);
    }
    done += n;
  }
  raw.reserve(corners.size());
  for (const auto& c : corners) raw.emplace_back(c[0], c[1], c[2]);
}

// Any other format through assimp: triangulated, identical vertices joined, the scene's
// transforms applied. Sets the mesh count, and the file's own scale where it states one.
void ReadWithAssimp(const std::filesystem::path& file, const std::string& ext,
                    const std::string& where, std::vector<Eigen::Vector3d>& raw,
                    std::vector<Eigen::Vector3i>& faces, CadMesh& out, double& file_scale) {
  Assimp::Importer importer;
  {
    std::error_code ec;
    importer.SetIOHandler(new ConfinedIOSystem(std::filesystem::absolute(file, ec).parent_path()));
  }
  // Points and lines are not surfaces; degenerate triangles are dropped.
  importer.SetPropertyInteger(AI_CONFIG_PP_SBP_REMOVE,
                              aiPrimitiveType_POINT | aiPrimitiveType_LINE);
  const aiScene* scene =
      importer.ReadFile(file.string(), aiProcess_Triangulate | aiProcess_JoinIdenticalVertices |
                                           aiProcess_PreTransformVertices | aiProcess_SortByPType |
                                           aiProcess_FindDegenerates);
  if (!scene)
    throw std::runtime_error(where + "not a readable mesh (" + importer.GetErrorString() + ")");
  // Units: assimp applies Collada's <unit>; FBX states a scale factor in centimetres.
  if (ext == ".dae") out.unit_source = "file metadata (Collada unit, applied by the reader)";
  if (scene->mMetaData) {
    double factor = 0.0;
    if (scene->mMetaData->Get("UnitScaleFactor", factor) && factor > 0.0 && ext == ".fbx") {
      file_scale = factor / 100.0;
      out.unit_source = "file metadata (UnitScaleFactor)";
    }
  }
  for (unsigned m = 0; m < scene->mNumMeshes; ++m) {
    const aiMesh* mesh = scene->mMeshes[m];
    if (!(mesh->mPrimitiveTypes & aiPrimitiveType_TRIANGLE)) continue;
    ++out.source_meshes;
    const int base = static_cast<int>(raw.size());
    for (unsigned i = 0; i < mesh->mNumVertices; ++i)
      raw.emplace_back(mesh->mVertices[i].x, mesh->mVertices[i].y, mesh->mVertices[i].z);
    for (unsigned f = 0; f < mesh->mNumFaces; ++f) {
      const aiFace& face = mesh->mFaces[f];
      if (face.mNumIndices != 3) continue;
      faces.emplace_back(base + static_cast<int>(face.mIndices[0]),
                         base + static_cast<int>(face.mIndices[1]),
                         base + static_cast<int>(face.mIndices[2]));
    }
  }
}

}  // namespace

CadMesh LoadCadMesh(const std::filesystem::path& file, const CadImportOptions& options) {
  const std::string where = file.string() + ": ";
  std::error_code ec;
  if (!std::filesystem::is_regular_file(file, ec)) throw std::runtime_error(where + "no such file");
  const auto bytes = std::filesystem::file_size(file, ec);
  if (ec || bytes == 0) throw std::runtime_error(where + "empty file");
  std::string ext = file.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char c) { return std::tolower(c); });
  // What assimp would misread, hang on or allocate for is refused first.
  const bool binary_stl = ext == ".stl" && CheckBinaryStl(file, bytes, where);
  if (ext == ".ply") CheckPlyFile(file, where);
  if (ext == ".glb") CheckGlbChunks(file, bytes, where);
  if (ext == ".obj") CheckObjFaces(file, where);
  // The mesh in the file's units and axes.
  std::vector<Eigen::Vector3d> raw;
  std::vector<Eigen::Vector3i> faces;
  CadMesh out;
  double file_scale = 1.0;
  out.unit_source = "format default (metres)";
  if (binary_stl) {
    ReadBinaryStl(file, bytes, where, raw, faces);
    out.source_meshes = 1;
  } else {
    ReadWithAssimp(file, ext, where, raw, faces, out, file_scale);
  }
  out.metres_per_unit = file_scale;
  if (options.metres_per_unit) {
    out.metres_per_unit = *options.metres_per_unit;
    out.unit_source = "--unit";
  }
  // Up axis: Collada and glTF come out of the reader y-up; STL and PLY are CAD's z-up; OBJ has
  // no convention (y-up is the common one).
  out.up = (ext == ".dae" || ext == ".gltf" || ext == ".glb" || ext == ".obj" || ext == ".fbx") ? UpAxis::kY : UpAxis::kZ;
  out.up_source = "format convention";
  if (options.up) {
    out.up = *options.up;
    out.up_source = "--up";
  }
  const double s = out.metres_per_unit;
  out.mesh.vertices.reserve(raw.size());
  for (std::size_t i = 0; i < raw.size(); ++i) {
    const Eigen::Vector3d& v = raw[i];
    const Eigen::Vector3d p = out.up == UpAxis::kZ ? v : Eigen::Vector3d(v.x(), -v.z(), v.y());
    if (!p.allFinite()) throw std::runtime_error(where + "vertex " + std::to_string(i) + " is not a finite number");
    out.mesh.vertices.push_back(s * p);
  }
  out.mesh.triangles = std::move(faces);
  if (out.mesh.triangles.empty()) throw std::runtime_error(where + "no triangles (points, lines or nothing)");
  Eigen::Vector3d lo = out.mesh.vertices[0], hi = lo;
  for (const auto& t : out.mesh.triangles) {
    const Eigen::Vector3d& a = out.mesh.vertices[t[0]];
    out.area_m2 += 0.5 * (out.mesh.vertices[t[1]] - a).cross(out.mesh.vertices[t[2]] - a).norm();
  }
  for (const auto& v : out.mesh.vertices) {
    lo = lo.cwiseMin(v);
    hi = hi.cwiseMax(v);
  }
  const double extent = (hi - lo).maxCoeff();
  if (!(out.area_m2 > 1e-9)) throw std::runtime_error(where + "zero surface area");
  // A pipe a robot drives through is decimetres to kilometres; anything else is a wrong unit.
  if (extent < 0.2 || extent > 50000.0) {
    char what[200];
    std::snprintf(what, sizeof(what), "absurd size: %.4g m across (at %.4g m per unit); give --unit", extent,
                  out.metres_per_unit);
    throw std::runtime_error(where + what);
  }
  return out;
}

void WriteBinaryStl(const TriangleMesh& mesh, const std::filesystem::path& file) {
  std::ofstream out(file, std::ios::binary | std::ios::trunc);
  if (!out) throw std::runtime_error(file.string() + ": cannot write");
  char header[80] = "pipeslam binary STL, metres";
  out.write(header, sizeof(header));
  const auto n = static_cast<std::uint32_t>(mesh.triangles.size());
  out.write(reinterpret_cast<const char*>(&n), sizeof(n));
  char record[50] = {};
  for (const auto& t : mesh.triangles) {
    float f[12] = {};
    const Eigen::Vector3d& a = mesh.vertices[static_cast<std::size_t>(t[0])];
    const Eigen::Vector3d cross = (mesh.vertices[static_cast<std::size_t>(t[1])] - a).cross(mesh.vertices[static_cast<std::size_t>(t[2])] - a);
    const Eigen::Vector3d normal = cross.norm() > 0 ? Eigen::Vector3d(cross.normalized()) : Eigen::Vector3d::Zero();
    for (int k = 0; k < 3; ++k) f[k] = static_cast<float>(normal[k]);
    for (int v = 0; v < 3; ++v)
      for (int k = 0; k < 3; ++k) f[3 + 3 * v + k] = static_cast<float>(mesh.vertices[static_cast<std::size_t>(t[v])][k]);
    std::memcpy(record, f, sizeof(f));
    out.write(record, sizeof(record));
  }
  out.close();
  if (!out) throw std::runtime_error(file.string() + ": write failed");
}

namespace {

std::atomic<CadMeshLoader> g_loader{nullptr};
}  // namespace

void SetCadMeshLoader(CadMeshLoader loader) { g_loader = loader; }

CadMesh LoadUntrustedCadMesh(const std::filesystem::path& file, const CadImportOptions& options) {
  const CadMeshLoader loader = g_loader.load();
  return loader ? loader(file, options) : LoadCadMesh(file, options);
}

}  // namespace pipeslam
