// Where the overview's place names go on the picture: each label as close to its point as it
// can be without covering another label, the colour bar or the title and legend bands.
// Kunming's four-way X2 and opening O6 sit 12 m apart, a few pixels at the network view, and
// their names were printed over each other.
#pragma once

#include <Eigen/Core>
#include <vector>

namespace pipeslam {

struct LabelBox {
  Eigen::Vector2d anchor = Eigen::Vector2d::Zero();  // the labelled point, in pixels (y up)
  Eigen::Vector2d size = Eigen::Vector2d::Zero();    // the text's width and height, pixels
};

struct PixelRect {
  Eigen::Vector2d min = Eigen::Vector2d::Zero(), max = Eigen::Vector2d::Zero();
  bool Overlaps(const PixelRect& o) const;
};

// The lower-left corner of each label, in the order given. Candidates around the anchor are
// tried nearest first (the first: the corner on the anchor, as the text used to sit); a label
// takes the first that stays inside the image and clear of the reserved rectangles and of the
// labels placed before it. Where none is clear it takes the one that covers least.
std::vector<Eigen::Vector2d> PlaceLabels(const std::vector<LabelBox>& labels, double width_px,
                                         double height_px, const std::vector<PixelRect>& reserved);

}  // namespace pipeslam
