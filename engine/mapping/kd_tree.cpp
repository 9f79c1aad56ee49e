#include "mapping/kd_tree.h"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <limits>
#include <utility>

#include "core/parallel_for.h"

namespace pipeslam {
namespace {

constexpr std::uint32_t kLeafSize = 8;

struct Item {
  Eigen::Vector3f p;
  int index;
};

}  // namespace

KdTree3f::KdTree3f(const std::vector<Eigen::Vector3f>& points) {
  if (points.empty()) return;
  std::vector<Item> items(points.size());
  for (std::size_t i = 0; i < points.size(); ++i) items[i] = {points[i], static_cast<int>(i)};
  nodes_.reserve(points.size() / 4 + 1);
  // Build over the items, then keep them in the order the leaves hold them.
  struct Builder {
    std::vector<Item>& items;
    std::vector<Node>& nodes;
    std::uint32_t Build(std::uint32_t begin, std::uint32_t end) {
      const auto id = static_cast<std::uint32_t>(nodes.size());
      nodes.emplace_back();
      if (end - begin <= kLeafSize) {
        nodes[id].begin = begin;
        nodes[id].end = end;
        return id;
      }
      Eigen::Vector3f lo = items[begin].p, hi = lo;
      for (std::uint32_t i = begin + 1; i < end; ++i) {
        lo = lo.cwiseMin(items[i].p);
        hi = hi.cwiseMax(items[i].p);
      }
      int axis = 0;
      (hi - lo).maxCoeff(&axis);
      const std::uint32_t mid = begin + (end - begin) / 2;
      std::nth_element(items.begin() + begin, items.begin() + mid, items.begin() + end,
                       [axis](const Item& a, const Item& b) { return a.p[axis] < b.p[axis]; });
      const float split = items[mid].p[axis];
      const std::uint32_t left = Build(begin, mid);
      const std::uint32_t right = Build(mid, end);
      nodes[id].axis = axis;
      nodes[id].split = split;
      nodes[id].begin = left;
      nodes[id].end = right;
      return id;
    }
  } builder{items, nodes_};
  builder.Build(0, static_cast<std::uint32_t>(items.size()));
  points_.reserve(items.size());
  index_.reserve(items.size());
  for (const Item& it : items) {
    points_.push_back(it.p);
    index_.push_back(it.index);
  }
}

namespace {

// A subtree waiting on the search stack with q's offset from its cell along each axis (0 inside
// the cell's extent), as Arya and Mount's incremental distance keeps it: the squared norm of
// the offset is a lower bound on every point of the subtree. Bounding by the whole offset,
// not by the last split plane alone, is what prunes for a query far from every point.
struct Pending {
  std::uint32_t id;
  Eigen::Vector3f offset;
};

// Float rounding of the bound against a point's own squared distance: the bound is taken a
// little loose, so a subtree is skipped only when each of its points is farther for certain.
constexpr float kBoundSlack = 1.0f + 1e-5f;

}  // namespace

int KdTree3f::Nearest(const Eigen::Vector3f& q, float max_distance, float* distance2) const {
  if (nodes_.empty()) return -1;
  float best2 = max_distance * max_distance;
  int best = -1;
  // Depth-first, nearer child first; a subtree is skipped when its cell is farther than the
  // best so far, both when it is pushed and when it is taken (the best may have come closer
  // while it waited).
  Pending stack[64];
  int top = 0;
  stack[top++] = {0, Eigen::Vector3f::Zero()};
  while (top > 0) {
    const Pending at = stack[--top];
    if (at.offset.squaredNorm() > best2 * kBoundSlack) continue;
    const Node& n = nodes_[at.id];
    if (n.axis < 0) {
      for (std::uint32_t i = n.begin; i < n.end; ++i) {
        const float d2 = (points_[i] - q).squaredNorm();
        if (d2 <= best2) {
          best2 = d2;
          best = static_cast<int>(i);
        }
      }
      continue;
    }
    const float diff = q[n.axis] - n.split;
    Pending far{diff < 0.0f ? n.end : n.begin, at.offset};
    far.offset[n.axis] = diff;
    if (far.offset.squaredNorm() <= best2 * kBoundSlack) stack[top++] = far;  // after the near side
    stack[top++] = {diff < 0.0f ? n.begin : n.end, at.offset};
  }
  if (best < 0) return -1;
  if (distance2) *distance2 = best2;
  return index_[static_cast<std::size_t>(best)];
}

void KdTree3f::KNearest(const Eigen::Vector3f& q, int k, std::vector<int>& indices,
                        std::vector<float>* distances2) const {
  indices.clear();
  if (distances2) distances2->clear();
  if (nodes_.empty() || k <= 0) return;
  const auto wanted = static_cast<std::size_t>(std::min<std::size_t>(static_cast<std::size_t>(k), points_.size()));
  // The best so far, sorted by distance.
  std::vector<std::pair<float, std::uint32_t>> best;
  best.reserve(wanted + 1);
  const auto bound = [&] {
    return best.size() < wanted ? std::numeric_limits<float>::infinity() : best.back().first;
  };
  Pending stack[64];
  int top = 0;
  stack[top++] = {0, Eigen::Vector3f::Zero()};
  while (top > 0) {
    const Pending at = stack[--top];
    if (at.offset.squaredNorm() > bound() * kBoundSlack) continue;
    const Node& n = nodes_[at.id];
    if (n.axis < 0) {
      for (std::uint32_t i = n.begin; i < n.end; ++i) {
        const float d2 = (points_[i] - q).squaredNorm();
        if (d2 >= bound()) continue;
        const auto pos = std::upper_bound(best.begin(), best.end(), std::make_pair(d2, i));
        best.insert(pos, {d2, i});
        if (best.size() > wanted) best.pop_back();
      }
      continue;
    }
    const float diff = q[n.axis] - n.split;
    Pending far{diff < 0.0f ? n.end : n.begin, at.offset};
    far.offset[n.axis] = diff;
    stack[top++] = far;
    stack[top++] = {diff < 0.0f ? n.begin : n.end, at.offset};
  }
  for (const auto& [d2, i] : best) {
    indices.push_back(index_[i]);
    if (distances2) distances2->push_back(d2);
  }
}

bool KdTree3f::AnyWithin(const Eigen::Vector3f& q, float radius) const {
  return Nearest(q, radius) >= 0;
}

std::vector<Eigen::Vector3f> EstimateNormals(const std::vector<Eigen::Vector3f>& points,
                                             const KdTree3f& tree, int k, unsigned threads) {
  std::vector<Eigen::Vector3f> normals(points.size(), Eigen::Vector3f::Constant(std::nanf("")));
  const unsigned of = std::max(1u, threads);
  ParallelFor(of, [&](unsigned t) {
    std::vector<int> near;
    for (std::size_t i = t; i < points.size(); i += of) {
      tree.KNearest(points[i], k, near);
      if (near.size() < 3) continue;
      // Covariance about the neighbours' mean, in double (the points are local, but the
      // spread of a 10 cm neighbourhood is small against their coordinates).
      Eigen::Vector3d mean = Eigen::Vector3d::Zero();
      for (int j : near) mean += points[static_cast<std::size_t>(j)].cast<double>();
      mean /= static_cast<double>(near.size());
      Eigen::Matrix3d c = Eigen::Matrix3d::Zero();
      for (int j : near) {
        const Eigen::Vector3d d = points[static_cast<std::size_t>(j)].cast<double>() - mean;
        c += d * d.transpose();
      }
      Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig;
      eig.computeDirect(c);
      normals[i] = eig.eigenvectors().col(0).normalized().cast<float>();
    }
  });
  return normals;
}

}  // namespace pipeslam
