#include "io/ply_header.h"

#include <gtest/gtest.h>

#include <stdexcept>

namespace pipeslam {
namespace {

TEST(PlyHeader, ElementsPropertiesAndTheBodyOffset) {
  const std::string head =
      "ply\nformat binary_little_endian 1.0\ncomment made by hand\nelement vertex 3\n"
      "property float x\nproperty float y\nproperty float z\nproperty uchar red\n"
      "element face 1\nproperty list uchar int vertex_indices\nend_header\n";
  const PlyHeader h = ParsePlyHeader(head + "BODY", "t.ply: ");
  EXPECT_EQ(h.format, "binary_little_endian");
  ASSERT_EQ(h.elements.size(), 2u);
  EXPECT_EQ(h.elements[0].name, "vertex");
  EXPECT_EQ(h.elements[0].count, 3u);
  ASSERT_EQ(h.elements[0].properties.size(), 4u);
  EXPECT_EQ(h.elements[0].properties[3].type, "uchar");
  EXPECT_EQ(h.elements[1].properties[0].count_type, "uchar");
  EXPECT_EQ(h.elements[1].properties[0].type, "int");
  EXPECT_EQ(h.elements[1].properties[0].name, "vertex_indices");
  EXPECT_EQ(h.body_offset, head.size());
  EXPECT_EQ(PlyTypeSize("double"), 8);
  EXPECT_EQ(PlyTypeSize("quad"), 0);
}

TEST(PlyHeader, WindowsLineEndsReadTheSame) {
  const PlyHeader h = ParsePlyHeader(
      "ply\r\nformat ascii 1.0\r\nelement vertex 2\r\nproperty float x\r\nend_header\r\n", "");
  EXPECT_EQ(h.format, "ascii");
  ASSERT_EQ(h.elements.size(), 1u);
  EXPECT_EQ(h.elements[0].properties[0].name, "x");
}

TEST(PlyHeader, EachMalformedHeaderIsRefusedWithItsReason) {
  const auto reason = [](const std::string& head) {
    try {
      ParsePlyHeader(head, "bad.ply: ");
    } catch (const std::runtime_error& e) {
      return std::string(e.what());
    }
    return std::string("accepted");
  };
  EXPECT_EQ(reason("solid x\n"), "bad.ply: not a PLY file (no 'ply' magic)");
  EXPECT_EQ(reason("plyx\nend_header\n"), "bad.ply: not a PLY file (no 'ply' magic)");
  EXPECT_EQ(reason("ply\nformat ascii 1.0\nelement vertex 1\n"),
            "bad.ply: PLY header has no end_header line in its first 64 KB");
  EXPECT_EQ(reason("ply\nformat ascii 1.0\nelement vertex\nend_header\n"),
            "bad.ply: PLY element line 'element vertex' has no count");
  EXPECT_EQ(reason("ply\nformat ascii 1.0\nproperty float x\nend_header\n"),
            "bad.ply: PLY property line 'property float x' comes before any element");
  EXPECT_EQ(reason("ply\nformat ascii 1.0\nelement vertex 1\nproperty float128 x\nend_header\n"),
            "bad.ply: PLY property 'x' of element 'vertex' has an unknown type");
  EXPECT_EQ(reason("ply\nelement vertex 1\nproperty float x\nend_header\n"),
            "bad.ply: PLY header has no format line");
}

}  // namespace
}  // namespace pipeslam
