#include "label_layout.h"

#include <algorithm>
#include <limits>

namespace pipeslam {

bool PixelRect::Overlaps(const PixelRect& o) const {
  return min.x() < o.max.x() && o.min.x() < max.x() && min.y() < o.max.y() && o.min.y() < max.y();
}

namespace {

double OverlapArea(const PixelRect& a, const PixelRect& b) {
  const double w = std::min(a.max.x(), b.max.x()) - std::max(a.min.x(), b.min.x());
  const double h = std::min(a.max.y(), b.max.y()) - std::max(a.min.y(), b.min.y());
  return w > 0.0 && h > 0.0 ? w * h : 0.0;
}

}  // namespace

std::vector<Eigen::Vector2d> PlaceLabels(const std::vector<LabelBox>& labels, double width_px,
                                         double height_px, const std::vector<PixelRect>& reserved) {
  std::vector<Eigen::Vector2d> corners;
  std::vector<PixelRect> taken = reserved;
  const PixelRect image{{0.0, 0.0}, {width_px, height_px}};
  for (const LabelBox& label : labels) {
    const double w = label.size.x(), h = label.size.y();
    const double gap = 0.25 * h;
    // Offsets of the lower-left corner from the anchor: on it first (where the text always sat),
    // then beside, above and below it, nearest first (by the box centre's distance).
    std::vector<Eigen::Vector2d> offsets;
    const double dxs[] = {gap, -w - gap, -0.5 * w, w + gap, -1.5 * w - gap, -2.0 * w - gap, 2.0 * w};
    for (int k = -5; k <= 5; ++k) {
      for (double dx : dxs) offsets.push_back({dx, k * (h + gap) - (k < 0 ? h - (h + gap) : 0.0)});
    }
    const Eigen::Vector2d half = 0.5 * label.size;
    std::stable_sort(offsets.begin(), offsets.end(), [&](const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
      return (a + half).squaredNorm() < (b + half).squaredNorm();
    });
    offsets.insert(offsets.begin(), Eigen::Vector2d::Zero());
    Eigen::Vector2d best = label.anchor;
    double best_cover = std::numeric_limits<double>::infinity();
    for (const Eigen::Vector2d& offset : offsets) {
      const Eigen::Vector2d corner = label.anchor + offset;
      const PixelRect box{corner, corner + label.size};
      // Off the picture counts as covered.
      double cover = w * h - OverlapArea(box, image);
      for (const PixelRect& t : taken) cover += OverlapArea(box, t);
      if (cover < best_cover) {
        best_cover = cover;
        best = corner;
      }
      if (cover <= 0.0) break;
    }
    corners.push_back(best);
    taken.push_back({best, best + label.size});
  }
  return corners;
}

}  // namespace pipeslam
