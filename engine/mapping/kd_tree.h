// A static k-d tree over 3D points for the map's nearest-neighbour searches (ICP
// correspondences, the surface mesh's distance field and normals, map coverage).
//
// Why not PCL's KdTreeFLANN: Debian's FLANN opens an OpenMP parallel region for every single
// query (`#pragma omp parallel num_threads(params.cores)` in its knnSearch), and on a kunming
// run that bookkeeping took more than half of the ICP peer's time (perf: kernel and libgomp
// against 10 % in the search itself). This tree has no such overhead and may be searched from
// several threads at once (searches only read it).
//
// Built once by splitting the widest side of each node's box at the median, leaves of at most
// 8 points; the points are stored in leaf order, so a search touches few cache lines.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <vector>

namespace pipeslam {

class KdTree3f {
 public:
  KdTree3f() = default;
  explicit KdTree3f(const std::vector<Eigen::Vector3f>& points);

  std::size_t Size() const { return points_.size(); }
  // The point nearest to q not farther than max_distance: its index in the input, or -1.
  int Nearest(const Eigen::Vector3f& q, float max_distance, float* distance2 = nullptr) const;
  // The k nearest points to q (fewer if the tree holds fewer), nearest first: input indices
  // and, if asked, squared distances.
  void KNearest(const Eigen::Vector3f& q, int k, std::vector<int>& indices,
                std::vector<float>* distances2 = nullptr) const;
  // Whether any point lies within radius of q (inclusive).
  bool AnyWithin(const Eigen::Vector3f& q, float radius) const;

 private:
  struct Node {
    float split = 0.0f;
    std::int32_t axis = -1;           // -1: a leaf holding points [begin, end)
    std::uint32_t begin = 0, end = 0; // leaf range; for an inner node, its children's indices
  };
  std::vector<Eigen::Vector3f> points_;  // in leaf order
  std::vector<int> index_;               // points_[i] is input point index_[i]
  std::vector<Node> nodes_;
};

// Unit normal of each point from its k nearest neighbours (itself included): the eigenvector of
// their covariance with the smallest eigenvalue, unoriented; NaN where fewer than 3 points.
std::vector<Eigen::Vector3f> EstimateNormals(const std::vector<Eigen::Vector3f>& points,
                                             const KdTree3f& tree, int k, unsigned threads = 1);

}  // namespace pipeslam
