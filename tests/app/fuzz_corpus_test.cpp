// The fuzz corpus (tests/fuzz/corpus: inputs that crashed, hung or were mishandled, and their
// neighbours) replayed through every parser the product exposes: world YAML, TUM, recordings,
// each CAD format through the isolated importer, and HTTP request bodies against a real
// in-process server. Each must be accepted or refused with a message; none may crash, hang or
// answer 5xx. (The libFuzzer target in tests/fuzz grows the CAD corpus; this runs on every build.)
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <iterator>
#include <optional>
#include <thread>

#include "cad/cad_mesh.h"
#include "cad/network_extraction.h"
#include "cad_worker.h"
#include "eval/tum_io.h"
#include "io/recording.h"
#include "io/recording_blocks.h"
#include "serve_services.h"
#include "server.h"
#include "world/world_loader.h"

// After Eigen (httplib's system headers otherwise break Eigen's declarations).
#include <httplib.h>

namespace pipeslam {
namespace {

const std::filesystem::path kCorpus = PIPESLAM_FUZZ_CORPUS;

std::vector<std::filesystem::path> Files(const std::string& parser) {
  std::vector<std::filesystem::path> out;
  for (const auto& e : std::filesystem::directory_iterator(kCorpus / parser)) {
    if (e.is_regular_file()) out.push_back(e.path());
  }
  std::sort(out.begin(), out.end());
  EXPECT_FALSE(out.empty()) << parser;
  return out;
}

std::string Read(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

// What a refusal must look like: a message that names the input.
void ExpectNamed(const std::exception& e, const std::string& name) {
  EXPECT_NE(std::string(e.what()).find(name), std::string::npos) << e.what();
}

TEST(FuzzCorpus, WorldFiles) {
  for (const auto& f : Files("world")) {
    try {
      LoadWorldText(Read(f), f.filename().string());
      EXPECT_EQ(f.filename(), "valid.yaml") << "accepted";
    } catch (const std::exception& e) {
      ExpectNamed(e, f.filename().string());
    }
  }
}

TEST(FuzzCorpus, TumFiles) {
  for (const auto& f : Files("tum")) {
    try {
      ReadTum(f);
      EXPECT_EQ(f.filename(), "valid.tum") << "accepted";
    } catch (const std::exception& e) {
      ExpectNamed(e, f.filename().string());
    }
  }
}

TEST(FuzzCorpus, Recordings) {
  for (const auto& f : Files("recording")) {
    IgnoringSink sink;
    try {
      ReplayRecording(f, sink);
      EXPECT_EQ(f.filename(), "valid.psrec") << "accepted";
    } catch (const std::exception& e) {
      ExpectNamed(e, f.filename().string());
    }
  }
}

// Packed blocks (versions 3 and 4 pack alike, as they sit behind their checksum): each unpacks,
// or is refused with a message naming it; the valid one gives back whole records.
TEST(FuzzCorpus, PackedRecordingBlocks) {
  for (const auto& f : Files("block")) {
    std::ifstream in(f, std::ios::binary);
    const std::string bytes((std::istreambuf_iterator<char>(in)), {});
    try {
      const std::string records =
          UnpackRecordBlock(bytes.data(), bytes.size(), f.filename().string() + ": ", 4);
      EXPECT_EQ(f.filename(), "mixed.block") << "accepted";
      EXPECT_EQ(PackRecordBlock(records, 4), bytes) << f;
    } catch (const std::exception& e) {
      ExpectNamed(e, f.filename().string());
    }
  }
}

TEST(FuzzCorpus, CadModelsThroughTheIsolatedImporter) {
  UseCadWorker(PIPESLAM_BINARY);
  for (const auto& f : Files("cad")) {
    std::optional<CadMesh> cad;
    try {
      cad = LoadUntrustedCadMesh(f, {});
    } catch (const std::exception& e) {
      ExpectNamed(e, f.filename().string());
      continue;
    }
    // A model that loads is refused by the network extraction, as `pipeslam import` runs it
    // (branch_without_sections.obj: a branch whose sections never closed popped an empty list).
    try {
      ExtractPipeNetwork(cad->mesh, {});
      ADD_FAILURE() << f << " accepted: every model in the corpus is broken";
    } catch (const std::runtime_error& e) {
      EXPECT_GT(std::string(e.what()).size(), 10u) << f;
    }
  }
  SetCadMeshLoader(nullptr);
}

TEST(FuzzCorpus, HttpBodiesGetA4xx) {
  const auto dir = std::filesystem::temp_directory_path() / ("pipeslam_fuzz_http_" + std::to_string(::getpid()));
  std::filesystem::remove_all(dir);
  ServerConfig config;
  config.port = 0;
  config.runs_dir = dir / "runs";
  config.web_dir = dir / "ui";
  std::filesystem::create_directories(config.web_dir);
  std::ofstream(config.web_dir / "index.html") << "<!doctype html>";
  WebServer server(config, MakeServerServices(dir / "worlds"));
  const int port = server.Bind();
  std::thread serving([&] { server.Serve(); });
  httplib::Client client("127.0.0.1", port);
  client.set_read_timeout(30, 0);
  client.set_default_headers({{"X-CSRF-Token", server.CsrfToken()}});
  for (const auto& f : Files("http")) {
    const std::string body = Read(f);
    for (const char* route : {"/api/plan", "/api/runs", "/api/runs/none/annotations"}) {
      const auto r = client.Post(route, body, "application/json");
      ASSERT_TRUE(r) << f << " " << route;
      EXPECT_GE(r->status, 400) << f << " " << route << ": " << r->body;
      EXPECT_LT(r->status, 500) << f << " " << route << ": " << r->body;
    }
  }
  EXPECT_EQ(client.Get("/api/runs")->body, "[]");
  server.Stop();
  serving.join();
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace pipeslam
