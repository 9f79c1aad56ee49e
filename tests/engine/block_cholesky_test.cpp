#include "estimation/block_cholesky.h"

#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <limits>
#include <random>
#include <set>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

namespace pipeslam {
namespace {

// A least-squares problem's normal equations on a random node pattern: a chain (each node tied
// to the next), a few hubs tied to many nodes (as the straights' lines and the wheels' scales
// are), and random pairs; each term a random dense Jacobian over its nodes. A = J^T J + I.
struct RandomSystem {
  std::vector<int> sizes;
  std::vector<std::vector<int>> terms;  // the nodes of each term
  std::vector<std::pair<int, int>> pairs;
  Eigen::MatrixXd dense;
  std::vector<int> offsets;
};

RandomSystem MakeSystem(int nodes, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_int_distribution<int> size(1, 15), node(0, nodes - 1);
  RandomSystem s;
  int dim = 0;
  for (int i = 0; i < nodes; ++i) {
    s.sizes.push_back(size(rng));
    s.offsets.push_back(dim);
    dim += s.sizes.back();
  }
  for (int i = 0; i + 1 < nodes; ++i) s.terms.push_back({i, i + 1});
  for (int hub = 0; hub < 3; ++hub) {
    const int h = node(rng);
    for (int i = 0; i < nodes; i += 3) {
      if (i != h) s.terms.push_back({h, i});
    }
  }
  for (int k = 0; k < nodes; ++k) {
    const int a = node(rng), b = node(rng), c = node(rng);
    std::set<int> distinct{a, b, c};
    s.terms.emplace_back(distinct.begin(), distinct.end());
  }
  s.dense = Eigen::MatrixXd::Identity(dim, dim);
  std::normal_distribution<double> n01;
  for (const auto& t : s.terms) {
    for (std::size_t i = 0; i < t.size(); ++i) {
      for (std::size_t j = i + 1; j < t.size(); ++j) s.pairs.emplace_back(t[i], t[j]);
    }
    Eigen::MatrixXd jacobian = Eigen::MatrixXd::Zero(4, dim);
    for (int v : t) {
      for (int r = 0; r < 4; ++r) {
        for (int c = 0; c < s.sizes[v]; ++c) jacobian(r, s.offsets[v] + c) = n01(rng);
      }
    }
    s.dense += jacobian.transpose() * jacobian;
  }
  return s;
}

// Writes the dense matrix's blocks into the factorisation's slots.
void Fill(BlockCholesky& chol, const RandomSystem& s) {
  chol.SetZero();
  const int n = static_cast<int>(s.sizes.size());
  std::set<std::pair<int, int>> written;
  const auto put = [&](int i, int j) {
    if (!written.insert({std::min(i, j), std::max(i, j)}).second) return;
    const BlockCholesky::Slot slot = chol.Locate(i, j);
    const int rows = slot.transposed ? s.sizes[j] : s.sizes[i];
    const int cols = slot.transposed ? s.sizes[i] : s.sizes[j];
    const int r0 = slot.transposed ? s.offsets[j] : s.offsets[i];
    const int c0 = slot.transposed ? s.offsets[i] : s.offsets[j];
    Eigen::Map<Eigen::MatrixXd, 0, Eigen::OuterStride<>>(chol.Values() + slot.offset, rows, cols,
                                                         Eigen::OuterStride<>(slot.stride)) =
        s.dense.block(r0, c0, rows, cols);
  };
  for (int i = 0; i < n; ++i) put(i, i);
  for (const auto& [i, j] : s.pairs) put(i, j);
}

TEST(BlockCholesky, SolvesAsADenseCholeskyDoes) {
  for (unsigned seed : {1u, 2u, 3u}) {
    const RandomSystem s = MakeSystem(120, seed);
    BlockCholesky chol(s.sizes, s.pairs);
    ASSERT_EQ(chol.Dimension(), s.dense.rows());
    Fill(chol, s);
    ASSERT_TRUE(chol.Factorize());
    std::mt19937 rng(seed + 10);
    std::normal_distribution<double> n01;
    Eigen::VectorXd b(chol.Dimension());
    for (int i = 0; i < b.size(); ++i) b[i] = n01(rng);
    Eigen::VectorXd x(chol.Dimension());
    chol.Solve(b.data(), x.data());
    const Eigen::VectorXd expected = s.dense.llt().solve(b);
    EXPECT_LT((x - expected).norm(), 1e-9 * expected.norm()) << "seed " << seed;
    EXPECT_LT((s.dense * x - b).norm(), 1e-9 * b.norm()) << "seed " << seed;
    EXPECT_GT(chol.Flops(), 0.0);
  }
}

// Factored again after new values are written (each of a smoothing's iterations), it solves the
// new matrix: nothing of the last factorisation is left in the panels.
TEST(BlockCholesky, FactorsTheNewValuesEachTime) {
  RandomSystem s = MakeSystem(60, 7);
  BlockCholesky chol(s.sizes, s.pairs);
  Fill(chol, s);
  ASSERT_TRUE(chol.Factorize());
  s.dense += 5.0 * Eigen::MatrixXd::Identity(s.dense.rows(), s.dense.cols());
  Fill(chol, s);
  ASSERT_TRUE(chol.Factorize());
  const Eigen::VectorXd b = Eigen::VectorXd::LinSpaced(chol.Dimension(), -1.0, 2.0);
  Eigen::VectorXd x(chol.Dimension());
  chol.Solve(b.data(), x.data());
  EXPECT_LT((s.dense * x - b).norm(), 1e-9 * b.norm());
}

TEST(BlockCholesky, ReportsAMatrixThatIsNotPositiveDefinite) {
  RandomSystem s = MakeSystem(40, 3);
  const int last = s.offsets.back();
  s.dense(last, last) = -1.0;  // a negative pivot somewhere in the order
  BlockCholesky chol(s.sizes, s.pairs);
  Fill(chol, s);
  EXPECT_FALSE(chol.Factorize());
  s.dense(last, last) = std::numeric_limits<double>::quiet_NaN();
  Fill(chol, s);
  EXPECT_FALSE(chol.Factorize());
}

TEST(BlockCholesky, RefusesBadInput) {
  EXPECT_THROW(BlockCholesky({3, 0}, {}), std::invalid_argument);
  EXPECT_THROW(BlockCholesky({3, 3}, {{0, 2}}), std::invalid_argument);
  BlockCholesky pair({2, 2, 2}, {{0, 1}});
  EXPECT_NO_THROW(pair.Locate(1, 0));
  EXPECT_NO_THROW(pair.Locate(0, 1));
  EXPECT_NE(pair.Locate(0, 1).transposed, pair.Locate(1, 0).transposed) << "one block held, once";
  // Node 2 shares a block with no node, in any elimination order.
  try {
    pair.Locate(0, 2);
    ADD_FAILURE() << "a block outside the pattern was located";
  } catch (const std::logic_error& e) {
    EXPECT_NE(std::string(e.what()).find("not in the pattern"), std::string::npos);
  }
  BlockCholesky empty({}, {});
  EXPECT_TRUE(empty.Factorize());
  EXPECT_EQ(empty.Dimension(), 0);
}

}  // namespace
}  // namespace pipeslam
