// Files are written whole or not at all: to "<name>.tmp.<pid>" in the same folder, flushed,
// then renamed over the target. A crash or full disk never leaves a half-written file.
#pragma once

#include <filesystem>
#include <cstdint>
#include <cstdio>
#include <string_view>

namespace pipeslam {

// Removes, below dir, the temporary files of writers that died ("<name>.tmp.<pid>" whose
// process is gone or a zombie); a killed run leaves them. Returns how many went.
int RemoveDeadWritersFiles(const std::filesystem::path& dir);

// Throws std::runtime_error("<path>: <what failed>").
void WriteFileAtomically(const std::filesystem::path& path, std::string_view contents);

// For large binary outputs written incrementally: Commit() renames into place; the destructor
// removes the temporary file if Commit() was never called.
class AtomicFileWriter {
 public:
  explicit AtomicFileWriter(const std::filesystem::path& path);
  ~AtomicFileWriter();
  AtomicFileWriter(const AtomicFileWriter&) = delete;
  AtomicFileWriter& operator=(const AtomicFileWriter&) = delete;

  void Write(const void* data, std::size_t bytes);
  void Commit();
  std::uint64_t BytesWritten() const { return bytes_; }

 private:
  std::filesystem::path path_;
  std::filesystem::path temp_;
  std::FILE* file_ = nullptr;
  std::uint64_t bytes_ = 0;
};

}  // namespace pipeslam
