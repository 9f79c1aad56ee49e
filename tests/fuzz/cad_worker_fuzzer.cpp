// libFuzzer target for CAD import as the server and `pipeslam import` do it: arbitrary bytes as
// a mesh file (the first byte picks the extension, as in cad_import_fuzzer.cpp) read by the
// isolated importer, a pipeslam-cad-worker child process with memory and time limits, whose
// answer this process decodes; the network extraction then runs here, under the sanitizers, on
// whatever loaded. assimp crashing in the child is the isolation working (a clean refusal);
// anything else that is not a returned mesh or a std::runtime_error is a finding.
//   PIPESLAM_CAD_WORKER=build/release/app/pipeslam-cad-worker build/fuzz/cad_worker_fuzzer ...
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <string>
#include <unistd.h>

#include "cad/cad_mesh.h"
#include "cad/network_extraction.h"
#include "cad_worker.h"

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  const char* worker = std::getenv("PIPESLAM_CAD_WORKER");
  if (worker == nullptr || !std::filesystem::exists(worker)) {
    std::fprintf(stderr, "cad_worker_fuzzer: set PIPESLAM_CAD_WORKER to the pipeslam-cad-worker executable\n");
    std::exit(2);
  }
  pipeslam::CadWorkerLimits limits;
  limits.memory_bytes = 1ull << 30;
  limits.cpu_seconds = 5;
  limits.wall_seconds = 8;
  pipeslam::UseCadWorker(worker, limits);
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const char* kExtensions[] = {".stl", ".obj", ".ply", ".dae", ".gltf", ".glb", ".off", ".3ds"};
  if (size < 1) return 0;
  const std::string ext = kExtensions[data[0] % 8];
  const auto dir = std::filesystem::temp_directory_path() / ("pipeslam_cad_fuzz_" + std::to_string(getpid()));
  std::filesystem::create_directories(dir);
  const auto path = dir / ("model" + ext);
  {
    std::ofstream out(path, std::ios::binary | std::ios::trunc);
    out.write(reinterpret_cast<const char*>(data + 1), static_cast<std::streamsize>(size - 1));
  }
  try {
    const pipeslam::CadMesh cad = pipeslam::LoadUntrustedCadMesh(path, {});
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
  return 0;
}
