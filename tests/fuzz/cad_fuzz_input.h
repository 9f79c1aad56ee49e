// What both CAD fuzz targets do with an input: the first byte picks the file extension (so
// every reader assimp has gets fed), the rest is the model, written to a file of its own, read
// by `load` (in-process or through the isolated importer), and the network extraction run on
// what loads with a small voxel budget so that each input stays fast. A model must either load
// or be refused with std::runtime_error; anything else is a finding.
#pragma once

#include <cstdint>
#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <string>
#include <unistd.h>

#include "cad/cad_mesh.h"
#include "cad/network_extraction.h"

template <typename Load>
void FuzzOneCadModel(const std::uint8_t* data, std::size_t size, const char* tag, Load load) {
  static const char* kExtensions[] = {".stl", ".obj", ".ply", ".dae", ".gltf", ".glb", ".off", ".3ds"};
  if (size < 1) return;
  const auto dir = std::filesystem::temp_directory_path() / (std::string(tag) + std::to_string(getpid()));
  std::filesystem::create_directories(dir);
  const auto path = dir / (std::string("model") + kExtensions[data[0] % 8]);
  {
    std::ofstream out(path, std::ios::binary | std::ios::trunc);
    out.write(reinterpret_cast<const char*>(data + 1), static_cast<std::streamsize>(size - 1));
  }
  try {
    const pipeslam::CadMesh cad = load(path);
    pipeslam::ExtractionSettings settings;
    settings.max_cells = 200000;
    try {
      pipeslam::ExtractPipeNetwork(cad.mesh, settings);
    } catch (const std::runtime_error&) {
    }
  } catch (const std::runtime_error&) {
  }
  std::error_code ec;
  std::filesystem::remove_all(dir, ec);
}
