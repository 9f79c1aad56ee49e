// The CAD importer in a child process. assimp reads whatever bytes it is given, and some files
// crash it; run in the server's own process that would take every run with it. The child is
// this program again (`pipeslam __cad-worker`, exec'd, so no state is shared), with an address
// space limit and a CPU-time limit, watched by a wall-clock limit; it hands back the mesh in a
// file. A crash, a limit or a refusal comes back as std::runtime_error naming the model.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "cad/cad_mesh.h"

namespace pipeslam {

struct CadWorkerLimits {
  std::uint64_t memory_bytes = 4ull << 30;  // the child's address space (a 1.9 M-triangle model peaks at 0.5 GB)
  int cpu_seconds = 240;
  int wall_seconds = 300;
};

// Registers the isolated loader (LoadUntrustedCadMesh goes through it from then on); `program`
// is this program's executable.
void UseCadWorker(const std::filesystem::path& program, const CadWorkerLimits& limits = {});

// Loads a model in a child process: what the registered loader calls.
CadMesh LoadCadMeshInWorker(const std::filesystem::path& file, const CadImportOptions& options);

// The child's side: `pipeslam __cad-worker FILE OUT UNIT UP` (UNIT and UP "-" when unset).
int CadWorkerCommand(const std::vector<std::string>& args);

}  // namespace pipeslam
