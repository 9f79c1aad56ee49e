// CAD upload through the real server services, in process, with cpp-httplib's client: a model
// becomes a listed, plannable world kept across a restart; refused models, taken names and bad
// parameters get their status and reason and leave nothing behind.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <sstream>
#include <thread>

#include "cad/cad_mesh.h"
#include "cad_worker.h"
#include "geometry/world_geometry.h"
#include "serve_services.h"
#include "world/world_loader.h"

// Last: <httplib.h> brings <resolv.h>, whose _res macro breaks Eigen's templates parsed after it.
#include <httplib.h>

namespace pipeslam {
namespace {

std::string ModelBytes(double scale) {
  const World world = LoadWorldText(
      "format: pipeslam-world/1\nname: b\nkind: pipes\ninner_diameter_m: 0.6\nbend_radius_m: 1.2\nnodes:\n"
      "  - {id: A, type: opening, at: [0, 0, 0]}\n  - {id: K, type: bend, at: [8, 0, 0]}\n"
      "  - {id: B, type: opening, at: [8, 6, 0]}\npipes:\n  - [A, K]\n  - [K, B]\n"
      "routes:\n  - {name: main, via: [A, K, B]}\n", "bend");
  TriangleMesh mesh = WorldGeometry::Build(world).mesh;
  for (auto& v : mesh.vertices) v *= scale;
  const auto file = std::filesystem::temp_directory_path() / ("pipeslam_serve_import_" + std::to_string(::getpid()) + ".stl");
  WriteBinaryStl(mesh, file);
  std::ifstream in(file, std::ios::binary);
  std::stringstream bytes;
  bytes << in.rdbuf();
  std::filesystem::remove(file);
  return bytes.str();
}

class ServeImport : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = std::filesystem::temp_directory_path() / ("pipeslam_serve_import_" + std::to_string(::getpid()));
    std::filesystem::remove_all(dir_);
    Start();
  }
  void TearDown() override {
    Stop();
    std::filesystem::remove_all(dir_);
  }
  void Start() {
    ServerConfig config;
    config.port = 0;
    config.runs_dir = dir_ / "runs";
    config.web_dir = dir_ / "ui";
    std::filesystem::create_directories(config.web_dir);
    std::ofstream(config.web_dir / "index.html") << "<!doctype html><title>ui</title>";
    server_ = std::make_unique<WebServer>(config, MakeServerServices(dir_ / "worlds"));
    const int port = server_->Bind();
    thread_ = std::thread([this] { server_->Serve(); });
    client_ = std::make_unique<httplib::Client>("127.0.0.1", port);
    client_->set_read_timeout(60, 0);
    client_->set_default_headers({{"X-CSRF-Token", server_->CsrfToken()}});
  }
  void Stop() {
    server_->Stop();
    thread_.join();
    server_.reset();
  }
  httplib::Result Upload(const std::string& query, const std::string& bytes) {
    return client_->Post(("/api/worlds?" + query).c_str(), bytes, "application/octet-stream");
  }
  std::vector<std::string> Leftovers() {
    std::vector<std::string> hidden;
    std::error_code ec;
    for (const auto& e : std::filesystem::directory_iterator(dir_ / "worlds", ec)) {
      if (e.path().filename().string().front() == '.') hidden.push_back(e.path().filename().string());
    }
    return hidden;
  }

  std::filesystem::path dir_;
  std::unique_ptr<WebServer> server_;
  std::thread thread_;
  std::unique_ptr<httplib::Client> client_;
};

TEST_F(ServeImport, UploadedModelBecomesAPlannableWorldKeptAcrossARestart) {
  const auto r = Upload("name=bend-cad&filename=Bend.STL", ModelBytes(1.0));
  ASSERT_TRUE(r);
  ASSERT_EQ(r->status, 201) << r->body;
  const auto summary = nlohmann::json::parse(r->body);
  EXPECT_EQ(summary["world"], "bend-cad");
  EXPECT_EQ(summary["file"], "Bend.STL");
  EXPECT_EQ(summary["openings"], 2);
  EXPECT_EQ(summary["bends"], 1);
  EXPECT_NEAR(summary["centreline_length_m"].get<double>(), 14.0, 0.14);
  EXPECT_TRUE(std::filesystem::exists(dir_ / "worlds" / "bend-cad" / "bend-cad.stl"));
  EXPECT_TRUE(std::filesystem::exists(dir_ / "worlds" / "bend-cad" / "world.yaml"));

  auto list = nlohmann::json::parse(client_->Get("/api/worlds")->body);
  bool listed = false;
  for (const auto& w : list) listed = listed || (w["name"] == "bend-cad" && w["imported"] == true);
  EXPECT_TRUE(listed);
  const auto world = client_->Get("/api/worlds/bend-cad");
  ASSERT_EQ(world->status, 200) << world->body;
  const auto plan = client_->Post("/api/plan", R"({"world": "bend-cad", "seed": 2})", "application/json");
  ASSERT_EQ(plan->status, 200) << plan->body;
  EXPECT_NEAR(nlohmann::json::parse(plan->body)["length_m"].get<double>(), 14.0, 1.0);

  // The name is taken now, by an upload and by a built-in world.
  EXPECT_EQ(Upload("name=bend-cad&filename=b.stl", ModelBytes(1.0))->status, 409);
  EXPECT_EQ(Upload("name=kunming&filename=b.stl", ModelBytes(1.0))->status, 409);

  Stop();
  Start();
  EXPECT_EQ(client_->Get("/api/worlds/bend-cad")->status, 200);
  EXPECT_TRUE(Leftovers().empty());
}

TEST_F(ServeImport, RefusalsNameTheProblemAndLeaveNothing) {
  // Narrower than the robots.
  auto r = Upload("name=small&filename=small.stl", ModelBytes(0.35));
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 422) << r->body;
  EXPECT_NE(r->body.find("small.stl: the pipe is"), std::string::npos) << r->body;
  EXPECT_NE(r->body.find("the robots need 0.25 m"), std::string::npos) << r->body;
  // Not a mesh at all.
  r = Upload("name=junk&filename=junk.obj", std::string("\x01\x02 binary junk \xff\xfe\x80", 17));
  EXPECT_EQ(r->status, 422) << r->body;
  EXPECT_NE(r->body.find("junk.obj: "), std::string::npos) << r->body;
  // Bad parameters.
  EXPECT_EQ(Upload("name=../up&filename=a.stl", "x")->status, 400);
  EXPECT_EQ(Upload("name=ok&filename=a.exe", "x")->status, 400);
  EXPECT_EQ(Upload("name=ok&filename=a.stl&unit=furlong", "x")->status, 400);
  EXPECT_EQ(Upload("name=ok&filename=a.stl&colour=red", "x")->status, 400);
  EXPECT_EQ(Upload("name=ok", "x")->status, 400);
  EXPECT_EQ(Upload("name=ok&filename=a.stl", "")->status, 400);
  EXPECT_FALSE(std::filesystem::exists(dir_ / "worlds" / "small"));
  EXPECT_FALSE(std::filesystem::exists(dir_ / "worlds" / "junk"));
  EXPECT_TRUE(Leftovers().empty());
  // A plan's refusal names the request's field, not the world file's key.
  const auto plan = client_->Post("/api/plan", R"({"world": "room", "d_max_m": 99, "speed_m_s": 0.2})", "application/json");
  ASSERT_TRUE(plan);
  EXPECT_EQ(plan->status, 400) << plan->body;
  EXPECT_NE(plan->body.find("d_max_m: 99 is outside 0.8 to 5"), std::string::npos) << plan->body;
  EXPECT_EQ(plan->body.find("d_max_cap_m"), std::string::npos) << plan->body;
  // The rule between two fields in the request's words, with no line of a file the operator
  // never saw (it read "plan: plan:17: mission: d_max_cap_m must exceed d_min_m by at least 0.2 m").
  const auto close = client_->Post("/api/plan", R"({"world": "room", "d_min_m": 2, "d_max_m": 2.1})", "application/json");
  ASSERT_TRUE(close);
  EXPECT_EQ(close->status, 400) << close->body;
  EXPECT_NE(close->body.find("d_max_m: 2.1 m must exceed d_min_m (2 m) by at least 0.2 m"), std::string::npos) << close->body;
  EXPECT_EQ(close->body.find("plan:"), std::string::npos) << close->body;
  EXPECT_EQ(close->body.find("d_max_cap_m"), std::string::npos) << close->body;
  // The JSON routes keep their 1 MB limit.
  EXPECT_EQ(client_->Post("/api/plan", std::string(2 << 20, ' '), "application/json")->status, 413);
}

// Models that crashed assimp (a face index out of range in an ASCII PLY, a list count of 255 in
// a binary one) are refused before it: the upload gets 422 with the reason, the server answers
// the next request, nothing is left in the worlds folder.
TEST_F(ServeImport, AModelThatCrashesTheImporterLeavesTheServerRunning) {
  UseCadWorker(PIPESLAM_CAD_WORKER);
  const std::string ascii =
      "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
      "element face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 99999\n";
  auto r = Upload("name=crash&filename=crash.ply", ascii);
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 422) << r->body;
  EXPECT_NE(r->body.find("crash.ply: "), std::string::npos) << r->body;
  EXPECT_EQ(r->body.find("/.upload-"), std::string::npos) << "a server path in the reply: " << r->body;
  std::string binary =
      "ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
      "property float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n";
  for (int i = 0; i < 9; ++i) binary += std::string("\0\0\x80\x3f", 4);
  binary += std::string("\xff", 1) + std::string(12, '\0');
  r = Upload("name=crash2&filename=crash2.ply", binary);
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 422) << r->body;
  EXPECT_EQ(client_->Get("/api/worlds")->status, 200);
  EXPECT_FALSE(std::filesystem::exists(dir_ / "worlds" / "crash"));
  EXPECT_TRUE(Leftovers().empty());
  SetCadMeshLoader(nullptr);
}

// The isolation itself, whatever the model: an importer child that dies of SIGSEGV, and one
// that hangs past its wall-clock limit, each give the upload a 422 naming the model and leave
// the server answering and nothing behind (real models that crash assimp are now refused
// before it, so the child here is a stand-in that crashes or hangs on any input).
TEST_F(ServeImport, AnImporterThatCrashesOrHangsIsContained) {
  const auto crash = dir_ / "crashing-worker.sh";
  std::ofstream(crash) << "#!/bin/sh\nkill -SEGV $$\n";
  const auto hang = dir_ / "hanging-worker.sh";
  std::ofstream(hang) << "#!/bin/sh\nexec sleep 30\n";
  std::filesystem::permissions(crash, std::filesystem::perms::owner_all);
  std::filesystem::permissions(hang, std::filesystem::perms::owner_all);
  const std::string ascii =
      "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
      "element face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n";
  UseCadWorker(crash);
  auto r = Upload("name=crash&filename=crash.ply", ascii);
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 422) << r->body;
  EXPECT_NE(r->body.find("crash.ply: the model crashed the importer (signal 11"), std::string::npos) << r->body;
  EXPECT_EQ(client_->Get("/api/worlds")->status, 200);
  CadWorkerLimits quick;
  quick.wall_seconds = 2;
  UseCadWorker(hang, quick);
  r = Upload("name=hang&filename=hang.ply", ascii);
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 422) << r->body;
  EXPECT_NE(r->body.find("hang.ply: the importer took longer than 2 s"), std::string::npos) << r->body;
  EXPECT_EQ(client_->Get("/api/worlds")->status, 200);
  EXPECT_FALSE(std::filesystem::exists(dir_ / "worlds" / "crash"));
  EXPECT_FALSE(std::filesystem::exists(dir_ / "worlds" / "hang"));
  EXPECT_TRUE(Leftovers().empty());
  SetCadMeshLoader(nullptr);
}

// A glTF whose buffer names a file outside the upload: refused the same way whether that file
// exists or not (so uploads cannot probe the server's files), and no server path in the reply.
TEST_F(ServeImport, AModelCannotReadOrProbeFilesOutsideItsUpload) {
  std::ofstream(dir_ / "secret.bin", std::ios::binary) << std::string(36, '\x01');
  const auto gltf = [](const std::string& uri) {
    return R"({"asset":{"version":"2.0"},"buffers":[{"uri":")" + uri + R"(","byteLength":36}],)"
           R"("bufferViews":[{"buffer":0,"byteLength":36}],"accessors":[{"bufferView":0,"componentType":5126,)"
           R"("count":3,"type":"VEC3","min":[0,0,0],"max":[1,1,0]}],"meshes":[{"primitives":[{"attributes":)"
           R"({"POSITION":0}}]}],"nodes":[{"mesh":0}],"scenes":[{"nodes":[0]}],"scene":0})";
  };
  const auto there = Upload("name=probe1&filename=p.gltf", gltf("../../secret.bin"));
  const auto absent = Upload("name=probe2&filename=p.gltf", gltf("../../absent.bin"));
  ASSERT_TRUE(there && absent);
  EXPECT_EQ(there->status, 422) << there->body;
  EXPECT_EQ(absent->status, 422) << absent->body;
  std::string a = there->body, b = absent->body;
  a.replace(a.find("secret"), 6, "X");
  b.replace(b.find("absent"), 6, "X");
  EXPECT_EQ(a, b);
  EXPECT_EQ(there->body.find(dir_.string()), std::string::npos) << there->body;
  EXPECT_EQ(there->body.find(".upload-"), std::string::npos) << there->body;
  EXPECT_TRUE(Leftovers().empty());
}

}  // namespace
}  // namespace pipeslam
