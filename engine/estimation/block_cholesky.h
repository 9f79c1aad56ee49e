// A sparse Cholesky factorisation A = L L^T of a symmetric positive definite matrix made of
// dense blocks on a fixed pattern: the normal equations of a keyframe chain, whose nodes are
// keyframes (a pose and its speed and biases, 15 columns), the straights' lines and the wheels'
// scales.
//
// Why not CHOLMOD through Ceres: on kunming's mission-end smoothing (65 300 parameter blocks,
// 32 642 keyframes) CHOLMOD's supernodal factorisation ran at about 1.4 GFlop/s. Its supernodes
// here are a few dozen columns, and each one costs an OpenMP region and BLAS calls on matrices
// too small for them (the README has the profile). The chain's own blocks need none of that:
// the nodes are ordered by approximate minimum degree (SuiteSparse's AMD, as Ceres orders its
// blocks), each node's column of L is one dense panel, and every update of a later panel goes
// to a place worked out once, before the first factorisation.
//
// Right-looking, by node: the node's diagonal block is factored, its panel below is solved
// against it, and the panel's outer product is subtracted from the panels of the nodes below.
#pragma once

#include <cstddef>
#include <utility>
#include <vector>

namespace pipeslam {

class BlockCholesky {
 public:
  // sizes[i]: node i's dimension (> 0). pairs: the node pairs (i, j), i != j, whose block of A
  // may be nonzero, in either order, repeats allowed.
  BlockCholesky(const std::vector<int>& sizes, const std::vector<std::pair<int, int>>& pairs);

  // Where block (i, j) of A is held, column-major with the given stride between columns:
  // rows of node i by columns of node j, or, when `transposed`, rows of node j by columns of
  // node i (only one of A_ij and A_ji is held). For i == j the whole diagonal square, of which
  // the factorisation reads the lower triangle.
  struct Slot {
    std::size_t offset = 0;
    int stride = 0;
    bool transposed = false;
  };
  Slot Locate(int i, int j) const;
  double* Values() { return values_.data(); }
  void SetZero();

  // Factors the matrix written into the slots, in place. False when it is not positive
  // definite (a pivot not positive and finite); the values are then no longer A.
  bool Factorize();
  // x = A^-1 b, both in the nodes' order with each node's entries at its offset (Offset(i)).
  void Solve(const double* b, double* x) const;

  int Nodes() const { return static_cast<int>(sizes_.size()); }
  int Dimension() const { return dimension_; }
  int Offset(int node) const { return offsets_[static_cast<std::size_t>(node)]; }
  // The factorisation's multiply-adds.
  double Flops() const { return flops_; }

 private:
  // Column c of the elimination order (node order_[c]): its panel holds the diagonal square
  // and then the blocks of the nodes in below_[below_begin_[c] .. below_begin_[c + 1]), in
  // increasing elimination order.
  int RowsOf(int c) const { return rows_[static_cast<std::size_t>(c)]; }
  std::vector<int> sizes_, offsets_;
  int dimension_ = 0;
  std::vector<int> order_, position_;  // position_[node] = its column in the order
  std::vector<int> below_;             // elimination columns, per column c
  std::vector<std::size_t> below_begin_;
  std::vector<int> below_row_;  // each below_ entry's first row in its column's panel
  std::vector<int> rows_;
  std::vector<std::size_t> panel_;  // each column's panel offset in values_
  // The updates of column c: for each pair (a, b) of its below_ entries with b >= a, where the
  // block (b, a) of its outer product is subtracted: an offset in values_ (in the panel of
  // column below_[a]), in the order the factorisation walks them.
  std::vector<std::size_t> target_;
  std::vector<double> values_;
  double flops_ = 0.0;
};

}  // namespace pipeslam
