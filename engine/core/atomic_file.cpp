#include "core/atomic_file.h"

#include <signal.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <fstream>
#include <stdexcept>
#include <string>
#include <vector>

namespace pipeslam {
namespace {

constexpr const char* kTempInfix = ".tmp.";

std::filesystem::path TempPathFor(const std::filesystem::path& path) {
  return path.string() + kTempInfix + std::to_string(::getpid());
}

// A process that exists and is not a zombie (a killed writer whose parent has not reaped it).
bool ProcessAlive(pid_t pid) {
  if (::kill(pid, 0) != 0) return errno != ESRCH;
  std::ifstream stat("/proc/" + std::to_string(pid) + "/stat");
  std::string line;
  std::getline(stat, line);
  const std::size_t close = line.rfind(')');
  return close == std::string::npos || close + 2 >= line.size() || line[close + 2] != 'Z';
}

std::runtime_error IoError(const std::filesystem::path& path, const char* what) {
  return std::runtime_error(path.string() + ": " + what + " (" + std::strerror(errno) + ")");
}

}  // namespace

int RemoveDeadWritersFiles(const std::filesystem::path& dir) {
  std::error_code ec;
  std::vector<std::filesystem::path> dead;
  for (auto it = std::filesystem::recursive_directory_iterator(dir, ec);
       !ec && it != std::filesystem::recursive_directory_iterator(); it.increment(ec)) {
    const std::string name = it->path().filename().string();
    const std::size_t at = name.rfind(kTempInfix);
    if (at == std::string::npos || !it->is_regular_file()) continue;
    const std::string pid = name.substr(at + std::strlen(kTempInfix));
    if (pid.empty() || pid.size() > 9 || pid.find_first_not_of("0123456789") != std::string::npos) continue;
    if (!ProcessAlive(static_cast<pid_t>(std::stol(pid)))) dead.push_back(it->path());
  }
  int removed = 0;
  for (const auto& p : dead) removed += std::filesystem::remove(p, ec);
  return removed;
}

void WriteFileAtomically(const std::filesystem::path& path, std::string_view contents) {
  AtomicFileWriter writer(path);
  writer.Write(contents.data(), contents.size());
  writer.Commit();
}

AtomicFileWriter::AtomicFileWriter(const std::filesystem::path& path)
    : path_(path), temp_(TempPathFor(path)) {
  if (path.has_parent_path()) {
    std::error_code ec;
    std::filesystem::create_directories(path.parent_path(), ec);
  }
  file_ = std::fopen(temp_.c_str(), "wb");
  if (file_ == nullptr) throw IoError(path_, "cannot create file");
}

AtomicFileWriter::~AtomicFileWriter() {
  if (file_ != nullptr) {
    std::fclose(file_);
    std::error_code ec;
    std::filesystem::remove(temp_, ec);
  }
}

void AtomicFileWriter::Write(const void* data, std::size_t bytes) {
  if (bytes == 0) return;
  if (std::fwrite(data, 1, bytes, file_) != bytes) throw IoError(path_, "write failed");
  bytes_ += bytes;
}

void AtomicFileWriter::Commit() {
  if (std::fflush(file_) != 0 || ::fsync(::fileno(file_)) != 0) {
    throw IoError(path_, "flush failed");
  }
  std::fclose(file_);
  file_ = nullptr;
  std::error_code ec;
  std::filesystem::rename(temp_, path_, ec);
  if (ec) {
    std::filesystem::remove(temp_, ec);
    throw std::runtime_error(path_.string() + ": cannot move into place: " + ec.message());
  }
}

}  // namespace pipeslam
