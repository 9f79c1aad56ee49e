#include "eval/tum_io.h"

#include <gtest/gtest.h>

#include <fstream>

namespace pipeslam {
namespace {

std::filesystem::path Temp(const std::string& name) {
  return std::filesystem::temp_directory_path() / ("pipeslam_tum_" + name);
}

TEST(TumIo, RoundTrip) {
  std::vector<StampedPose> poses(3);
  for (int i = 0; i < 3; ++i) {
    poses[i].stamp_s = 0.02 * i;
    poses[i].pose.world_p_body = {1.0 * i, -2.5, 3.25};
    poses[i].pose.world_q_body = Eigen::Quaterniond(Eigen::AngleAxisd(0.3 * i, Eigen::Vector3d::UnitZ()));
  }
  const auto path = Temp("rt.tum");
  WriteTum(path, poses, "test");
  const auto back = ReadTum(path);
  ASSERT_EQ(back.size(), 3u);
  for (int i = 0; i < 3; ++i) {
    EXPECT_NEAR(back[i].stamp_s, poses[i].stamp_s, 1e-6);
    EXPECT_NEAR((back[i].pose.world_p_body - poses[i].pose.world_p_body).norm(), 0.0, 1e-6);
    EXPECT_NEAR(back[i].pose.world_q_body.angularDistance(poses[i].pose.world_q_body), 0.0, 1e-8);
  }
  std::filesystem::remove(path);
}

TEST(TumIo, MalformedInputNamesFileAndLine) {
  const auto path = Temp("bad.tum");
  {
    std::ofstream out(path);
    out << "# comment\n0 1 2 3 0 0 0 1\n0.1 1 2 three 0 0 0 1\n";
  }
  try {
    ReadTum(path);
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("bad.tum:3:"), std::string::npos) << e.what();
  }
  {
    std::ofstream out(path);
    out << "0 1 2 3 0 0 0 2\n";
  }
  EXPECT_THROW(ReadTum(path), std::runtime_error);
  // 1e308 is a finite number, but its square in an APE is not: `eval` printed inf and exited 0.
  {
    std::ofstream out(path);
    out << "0 1 2 3 0 0 0 1\n1 1e308 2 3 0 0 0 1\n";
  }
  try {
    ReadTum(path);
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("bad.tum:2: position beyond 10 000 km"), std::string::npos) << e.what();
  }
  std::filesystem::remove(path);
  EXPECT_THROW(ReadTum(Temp("missing.tum")), std::runtime_error);
}

}  // namespace
}  // namespace pipeslam
