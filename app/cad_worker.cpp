#include "cad_worker.h"

#include <signal.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <mutex>
#include <new>
#include <stdexcept>
#include <thread>

#include "core/atomic_file.h"

namespace pipeslam {
namespace {

std::mutex g_mutex;
std::filesystem::path g_program;
CadWorkerLimits g_limits;

constexpr char kMagic[8] = {'P', 'S', 'C', 'A', 'D', 'M', 'S', '1'};

template <typename T>
void Put(std::string& out, const T& v) {
  out.append(reinterpret_cast<const char*>(&v), sizeof(T));
}
void PutString(std::string& out, const std::string& s) {
  Put(out, static_cast<std::uint64_t>(s.size()));
  out += s;
}

class Cursor {
 public:
  Cursor(const std::string& data, const std::string& name) : data_(data), name_(name) {}
  template <typename T>
  T Get() {
    Need(sizeof(T));
    T v;
    std::memcpy(&v, data_.data() + pos_, sizeof(T));
    pos_ += sizeof(T);
    return v;
  }
  std::string GetString() {
    const auto n = Get<std::uint64_t>();
    Need(n);
    std::string s = data_.substr(pos_, n);
    pos_ += n;
    return s;
  }
  void Need(std::uint64_t n) const {
    if (n > data_.size() - pos_) throw std::runtime_error(name_ + ": the importer's answer is truncated");
  }

 private:
  const std::string& data_;
  std::size_t pos_ = 0;
  std::string name_;
};

std::string Encode(const CadMesh& m) {
  std::string out(kMagic, sizeof(kMagic));
  Put(out, m.metres_per_unit);
  PutString(out, m.unit_source);
  Put(out, static_cast<std::uint8_t>(m.up == UpAxis::kY));
  PutString(out, m.up_source);
  Put(out, static_cast<std::int64_t>(m.source_meshes));
  Put(out, m.area_m2);
  Put(out, static_cast<std::uint64_t>(m.mesh.vertices.size()));
  Put(out, static_cast<std::uint64_t>(m.mesh.triangles.size()));
  for (const auto& v : m.mesh.vertices) out.append(reinterpret_cast<const char*>(v.data()), 3 * sizeof(double));
  for (const auto& t : m.mesh.triangles) out.append(reinterpret_cast<const char*>(t.data()), 3 * sizeof(int));
  return out;
}

CadMesh Decode(const std::string& data, const std::string& name) {
  Cursor c(data, name);
  c.Need(sizeof(kMagic));
  if (std::memcmp(data.data(), kMagic, sizeof(kMagic)) != 0) throw std::runtime_error(name + ": the importer's answer is not a mesh");
  for (std::size_t i = 0; i < sizeof(kMagic); ++i) c.Get<char>();
  CadMesh m;
  m.metres_per_unit = c.Get<double>();
  m.unit_source = c.GetString();
  m.up = c.Get<std::uint8_t>() ? UpAxis::kY : UpAxis::kZ;
  m.up_source = c.GetString();
  m.source_meshes = static_cast<int>(c.Get<std::int64_t>());
  m.area_m2 = c.Get<double>();
  const auto nv = c.Get<std::uint64_t>();
  const auto nt = c.Get<std::uint64_t>();
  // Bound both counts by the bytes there are before allocating.
  c.Need(nv * 3 * sizeof(double));
  if (nv > (1ull << 34) || nt > (1ull << 34)) throw std::runtime_error(name + ": the importer's answer is not a mesh");
  m.mesh.vertices.resize(nv);
  for (auto& v : m.mesh.vertices) {
    for (int k = 0; k < 3; ++k) v[k] = c.Get<double>();
  }
  c.Need(nt * 3 * sizeof(int));
  m.mesh.triangles.resize(nt);
  for (auto& t : m.mesh.triangles) {
    for (int k = 0; k < 3; ++k) {
      t[k] = c.Get<int>();
      if (t[k] < 0 || static_cast<std::uint64_t>(t[k]) >= nv) throw std::runtime_error(name + ": the importer's answer indexes no vertex");
    }
  }
  return m;
}

std::string Slurp(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

std::string UnitArg(const CadImportOptions& o) {
  if (!o.metres_per_unit) return "-";
  char buf[64];
  std::snprintf(buf, sizeof(buf), "%.17g", *o.metres_per_unit);
  return buf;
}

}  // namespace

void UseCadWorker(const std::filesystem::path& program, const CadWorkerLimits& limits) {
  {
    std::lock_guard lock(g_mutex);
    g_program = program;
    g_limits = limits;
  }
  SetCadMeshLoader(&LoadCadMeshInWorker);
}

CadMesh LoadCadMeshInWorker(const std::filesystem::path& file, const CadImportOptions& options) {
  std::filesystem::path program;
  CadWorkerLimits limits;
  {
    std::lock_guard lock(g_mutex);
    program = g_program;
    limits = g_limits;
  }
  const std::string name = file.string();
  // The answer and the error message come back in files of the child's own (mkstemp names).
  char out_template[] = "/tmp/pipeslam-cad-XXXXXX";
  const int fd = mkstemp(out_template);
  if (fd < 0) throw std::runtime_error(name + ": cannot create the importer's answer file");
  ::close(fd);
  const std::string out = out_template, err = out + ".err";
  struct Cleanup {
    std::string a, b;
    ~Cleanup() {
      std::error_code ec;
      std::filesystem::remove(a, ec);
      std::filesystem::remove(b, ec);
    }
  } cleanup{out, err};
  // Everything exec needs is made before the fork: between fork and exec the child of a
  // threaded process may only make async-signal-safe calls.
  std::vector<std::string> argv_s = {program.string(), "__cad-worker", name, out, UnitArg(options),
                                     options.up ? (*options.up == UpAxis::kY ? "y" : "z") : "-"};
  std::vector<char*> argv;
  for (auto& a : argv_s) argv.push_back(a.data());
  argv.push_back(nullptr);
  rlimit memory{static_cast<rlim_t>(limits.memory_bytes), static_cast<rlim_t>(limits.memory_bytes)};
  rlimit cpu{static_cast<rlim_t>(limits.cpu_seconds), static_cast<rlim_t>(limits.cpu_seconds + 5)};
  const pid_t pid = fork();
  if (pid < 0) throw std::runtime_error(name + ": cannot start the importer (" + std::strerror(errno) + ")");
  if (pid == 0) {
    setrlimit(RLIMIT_AS, &memory);
    setrlimit(RLIMIT_CPU, &cpu);
    rlimit no_core{0, 0};
    setrlimit(RLIMIT_CORE, &no_core);
    execv(argv[0], argv.data());
    _exit(127);
  }
  int status = 0;
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(limits.wall_seconds);
  bool timed_out = false;
  for (;;) {
    const pid_t r = waitpid(pid, &status, WNOHANG);
    if (r == pid) break;
    if (r < 0 && errno != EINTR) throw std::runtime_error(name + ": lost the importer (" + std::strerror(errno) + ")");
    if (std::chrono::steady_clock::now() > deadline) {
      kill(pid, SIGKILL);
      waitpid(pid, &status, 0);
      timed_out = true;
      break;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  if (timed_out) {
    throw std::runtime_error(name + ": the importer took longer than " + std::to_string(limits.wall_seconds) +
                             " s on this model; it is refused");
  }
  if (WIFSIGNALED(status)) {
    const int sig = WTERMSIG(status);
    if (sig == SIGXCPU || sig == SIGKILL) {
      throw std::runtime_error(name + ": the importer ran out of its " + std::to_string(limits.cpu_seconds) +
                               " s of CPU time on this model; it is refused");
    }
    throw std::runtime_error(name + ": the model crashed the importer (signal " + std::to_string(sig) + ", " +
                             strsignal(sig) + "); it is refused, nothing else was affected");
  }
  const int code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  if (code == 127) throw std::runtime_error(name + ": cannot run the importer " + program.string());
  if (code != 0) {
    std::string message = Slurp(err);
    while (!message.empty() && (message.back() == '\n' || message.back() == '\r')) message.pop_back();
    if (message.empty()) message = name + ": the importer failed (exit " + std::to_string(code) + ")";
    throw std::runtime_error(message);
  }
  return Decode(Slurp(out), name);
}

int CadWorkerCommand(const std::vector<std::string>& args) {
  if (args.size() != 4) {
    std::fprintf(stderr, "__cad-worker FILE OUT UNIT UP: an internal command of pipeslam\n");
    return 2;
  }
  const std::string err = args[1] + ".err";
  try {
    CadImportOptions options;
    if (args[2] != "-") options.metres_per_unit = std::stod(args[2]);
    if (args[3] != "-") options.up = args[3] == "y" ? UpAxis::kY : UpAxis::kZ;
    const CadMesh mesh = LoadCadMesh(args[0], options);
    const std::string bytes = Encode(mesh);
    std::ofstream out(args[1], std::ios::binary | std::ios::trunc);
    out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
    if (!out) throw std::runtime_error(args[1] + ": cannot write the importer's answer");
    return 0;
  } catch (const std::bad_alloc&) {
    std::ofstream(err) << args[0] << ": the model needs more memory than the importer may use; it is refused\n";
    return 1;
  } catch (const std::exception& e) {
    std::ofstream(err) << e.what() << "\n";
    return 1;
  }
}

}  // namespace pipeslam
