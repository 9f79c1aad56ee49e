// A CAD or mesh file (whatever assimp reads: STL, OBJ, Collada, glTF/GLB, PLY, ...) as one
// triangle mesh in metres with z up, all meshes and node transforms applied. Refuses, with the
// file and the reason, what is not a usable mesh.
#pragma once

#include <filesystem>
#include <optional>
#include <string>

#include "core/triangle_mesh.h"

namespace pipeslam {

enum class UpAxis { kZ, kY };

struct CadImportOptions {
  std::optional<double> metres_per_unit;  // --unit: m 1, mm 0.001, inch 0.0254; else the file's
  std::optional<UpAxis> up;               // --up; else the format's convention
};

struct CadMesh {
  TriangleMesh mesh;            // metres, z up
  double metres_per_unit = 1.0; // what was applied
  std::string unit_source;      // "file metadata", "--unit", "format default (metres)"
  UpAxis up = UpAxis::kZ;
  std::string up_source;
  int source_meshes = 0;
  double area_m2 = 0.0;
};

// Throws std::runtime_error("<file>: <what is wrong>"). Runs assimp in this process.
CadMesh LoadCadMesh(const std::filesystem::path& file, const CadImportOptions& options);

// What every caller that reads a model it did not make goes through: assimp runs on untrusted
// bytes and some files crash it (a PLY face index out of range segfaults in its
// post-processing). The program registers a loader that runs LoadCadMesh in a child process
// with memory and time limits (app/cad_worker.h); without one, this is LoadCadMesh.
using CadMeshLoader = CadMesh (*)(const std::filesystem::path& file, const CadImportOptions& options);
void SetCadMeshLoader(CadMeshLoader loader);
CadMesh LoadUntrustedCadMesh(const std::filesystem::path& file, const CadImportOptions& options);

// Binary STL in metres (the benchmark's generated models). Throws std::runtime_error naming
// the file when it cannot be written.
void WriteBinaryStl(const TriangleMesh& mesh, const std::filesystem::path& file);

std::optional<double> ParseUnit(const std::string& name);  // m, mm, cm, inch, in, ft
std::optional<UpAxis> ParseUpAxis(const std::string& name);  // z, y

}  // namespace pipeslam
