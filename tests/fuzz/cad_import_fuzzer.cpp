// libFuzzer target for the CAD importer: arbitrary bytes as a mesh file (the first byte picks
// the extension, so every reader assimp has gets fed). Whatever the input, the importer must
// either return a mesh or throw std::runtime_error with a message; the network extraction runs
// on what loads, with a small voxel budget so that each input stays fast.
#include "cad_fuzz_input.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  FuzzOneCadModel(data, size, "pipeslam_fuzz_", [](const std::filesystem::path& p) { return pipeslam::LoadCadMesh(p, {}); });
  return 0;
}
