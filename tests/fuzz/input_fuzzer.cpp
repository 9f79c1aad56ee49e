// libFuzzer target for pipeslam's own parsers: the first byte picks one, the rest is its input.
//   0: a world file (YAML, with every bound the loader checks)
//   1: a TUM trajectory
//   2: a recording (metadata, block checksums, every record into a sink that drops them)
//   3: a packed recording block (version 3's, behind its checksum: unpacked directly)
//   4: a GLB surface tile (the run's only copy of its surface when it writes pictures)
// Whatever the bytes, a parser returns or throws a std::exception with a message; a crash, a
// sanitizer report or a hang is a finding. Run by `./setup.sh test` for a bounded time.
#include <unistd.h>

#include <cstdint>
#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <string>

#include "eval/tum_io.h"
#include "io/glb_reader.h"
#include "io/recording.h"
#include "io/recording_blocks.h"
#include "world/world_loader.h"

namespace {

std::filesystem::path Written(const std::uint8_t* data, std::size_t size, const char* ext) {
  const auto path = std::filesystem::temp_directory_path() /
                    ("pipeslam_input_fuzz_" + std::to_string(getpid()) + ext);
  std::ofstream out(path, std::ios::binary);
  out.write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
  return path;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size < 1) return 0;
  const int parser = data[0] % 5;
  ++data;
  --size;
  // A parser that reads a file: the bytes written to one, parsed, and the file removed whatever
  // the parser did.
  const auto from_file = [&](const char* ext, const auto& parse) {
    const auto path = Written(data, size, ext);
    try {
      parse(path);
    } catch (const std::exception&) {
    }
    std::filesystem::remove(path);
  };
  try {
    if (parser == 0) {
      pipeslam::LoadWorldText(std::string(reinterpret_cast<const char*>(data), size), "fuzz.yaml");
    } else if (parser == 1) {
      from_file(".tum", [](const std::filesystem::path& p) { pipeslam::ReadTum(p); });
    } else if (parser == 2) {
      from_file(".psrec", [](const std::filesystem::path& p) {
        pipeslam::IgnoringSink sink;
        pipeslam::ReplayRecording(p, sink, [](pipeslam::RobotId, const pipeslam::StampedPose&) {});
      });
    } else if (parser == 3) {
      pipeslam::UnpackRecordBlock(reinterpret_cast<const char*>(data), size,
                                  "fuzz block: ", pipeslam::kRecordingVersion);
    } else {
      from_file(".glb", [](const std::filesystem::path& p) { pipeslam::ReadGlbMesh(p); });
    }
  } catch (const std::exception&) {
  }
  return 0;
}
