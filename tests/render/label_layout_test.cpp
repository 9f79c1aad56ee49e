#include "label_layout.h"

#include <gtest/gtest.h>

namespace pipeslam {
namespace {

PixelRect Box(const Eigen::Vector2d& corner, const LabelBox& l) { return {corner, corner + l.size}; }

// A label with room keeps the place it always had: its lower-left corner on its point.
TEST(LabelLayout, AFreeLabelSitsOnItsPoint) {
  const LabelBox a{{100, 100}, {80, 14}};
  const auto corners = PlaceLabels({a}, 640, 360, {});
  ASSERT_EQ(corners.size(), 1u);
  EXPECT_EQ(corners[0], a.anchor);
}

// Two places a few pixels apart (kunming's X2 and O6 at the network view): the second name
// moves off the first and stays near its point.
TEST(LabelLayout, NamesOfNearbyPlacesDoNotCoverEachOther) {
  const LabelBox x2{{300, 200}, {110, 14}}, o6{{304, 202}, {100, 14}};
  const auto corners = PlaceLabels({x2, o6}, 640, 360, {});
  ASSERT_EQ(corners.size(), 2u);
  EXPECT_FALSE(Box(corners[0], x2).Overlaps(Box(corners[1], o6)));
  EXPECT_LT((corners[1] - o6.anchor).norm(), 3.0 * 110);
}

// A name at the picture's right edge, under the colour bar, moves left of its point and out of
// the bar; one in the top band (the title) moves down.
TEST(LabelLayout, NamesStayInThePictureAndOffTheReservedBands) {
  const double w = 640, h = 360;
  const std::vector<PixelRect> reserved = {{{0.86 * w, 0.10 * h}, {w, 0.93 * h}},
                                           {{0.0, h - 30}, {w, h}}};
  const LabelBox edge{{600, 180}, {90, 14}}, top{{200, 345}, {90, 14}};
  const auto corners = PlaceLabels({edge, top}, w, h, reserved);
  for (std::size_t i = 0; i < corners.size(); ++i) {
    const LabelBox& l = i == 0 ? edge : top;
    const PixelRect b = Box(corners[i], l);
    EXPECT_GE(b.min.x(), 0.0);
    EXPECT_LE(b.max.x(), w);
    EXPECT_GE(b.min.y(), 0.0);
    EXPECT_LE(b.max.y(), h);
    for (const PixelRect& r : reserved) EXPECT_FALSE(b.Overlaps(r)) << "label " << i;
  }
}

// Crowded beyond what the candidates can clear: every label still gets a place (the one that
// covers least), none is dropped.
TEST(LabelLayout, ACrowdStillGetsEveryName) {
  std::vector<LabelBox> crowd(40, LabelBox{{320, 180}, {120, 14}});
  const auto corners = PlaceLabels(crowd, 640, 360, {});
  EXPECT_EQ(corners.size(), crowd.size());
}

}  // namespace
}  // namespace pipeslam
