// `pipeslam-cad-worker __cad-worker FILE OUT UNIT UP`: the CAD importer's child process (see
// cad_worker.h), installed beside `pipeslam`, which falls back to running itself when it is
// missing.
#include <csignal>
#include <cstdio>
#include <string>
#include <vector>

#include "cad_worker.h"

int main(int argc, char** argv) {
  std::signal(SIGXFSZ, SIG_IGN);
  if (argc < 2 || std::string(argv[1]) != "__cad-worker") {
    std::fprintf(stderr, "pipeslam-cad-worker: the CAD importer's child process of pipeslam, not run by hand\n");
    return 2;
  }
  return pipeslam::CadWorkerCommand(std::vector<std::string>(argv + 2, argv + argc));
}
