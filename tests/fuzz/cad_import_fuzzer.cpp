// libFuzzer target for the CAD importer: arbitrary bytes as a mesh file (the first byte picks
// the extension, so every reader assimp has gets fed). Whatever the input, the importer must
// either return a mesh or throw std::runtime_error with a message; the network extraction runs
// on what loads, with a small voxel budget so that each input stays fast.
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <string>
#include <unistd.h>

#include "cad/cad_mesh.h"
#include "cad/network_extraction.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const char* kExtensions[] = {".stl", ".obj", ".ply", ".dae", ".gltf", ".glb", ".off", ".3ds"};
  if (size < 1) return 0;
  const std::string ext = kExtensions[data[0] % 8];
  const auto path = std::filesystem::temp_directory_path() / ("pipeslam_fuzz_" + std::to_string(getpid()) + ext);
  {
    std::ofstream out(path, std::ios::binary);
    out.write(reinterpret_cast<const char*>(data + 1), static_cast<std::streamsize>(size - 1));
  }
  try {
    const pipeslam::CadMesh cad = pipeslam::LoadCadMesh(path, {});
    pipeslam::ExtractionSettings settings;
    settings.max_cells = 200000;
    try {
      pipeslam::ExtractPipeNetwork(cad.mesh, settings);
    } catch (const std::runtime_error&) {
    }
  } catch (const std::runtime_error&) {
  }
  std::error_code ec;
  std::filesystem::remove(path, ec);
  return 0;
}
