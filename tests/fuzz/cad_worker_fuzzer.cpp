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

#include "cad_fuzz_input.h"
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
  FuzzOneCadModel(data, size, "pipeslam_cad_fuzz_",
                  [](const std::filesystem::path& p) { return pipeslam::LoadUntrustedCadMesh(p, {}); });
  return 0;
}
