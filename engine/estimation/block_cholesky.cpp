#include "estimation/block_cholesky.h"

#include <suitesparse/amd.h>

#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace pipeslam {
namespace {

using PanelMap = Eigen::Map<Eigen::MatrixXd, 0, Eigen::OuterStride<>>;
using ConstPanelMap = Eigen::Map<const Eigen::MatrixXd, 0, Eigen::OuterStride<>>;

}  // namespace

BlockCholesky::BlockCholesky(const std::vector<int>& sizes,
                             const std::vector<std::pair<int, int>>& pairs)
    : sizes_(sizes) {
  const int n = static_cast<int>(sizes_.size());
  offsets_.resize(sizes_.size());
  for (int i = 0; i < n; ++i) {
    if (sizes_[i] <= 0)
      throw std::invalid_argument("BlockCholesky: node " + std::to_string(i) + " has no columns");
    offsets_[i] = dimension_;
    dimension_ += sizes_[i];
  }
  // The node graph, both triangles, as AMD takes it (columns sorted, no repeats).
  std::vector<int> degree(sizes_.size() + 1, 0);
  for (const auto& [i, j] : pairs) {
    if (i < 0 || j < 0 || i >= n || j >= n)
      throw std::invalid_argument("BlockCholesky: a pair names a node out of range");
    if (i == j) continue;
    ++degree[i + 1];
    ++degree[j + 1];
  }
  std::vector<int> ap(sizes_.size() + 1, 0);
  for (int i = 0; i < n; ++i) ap[i + 1] = ap[i] + degree[i + 1];
  std::vector<int> ai(ap.back());
  std::vector<int> fill(ap.begin(), ap.end() - 1);
  for (const auto& [i, j] : pairs) {
    if (i == j) continue;
    ai[fill[i]++] = j;
    ai[fill[j]++] = i;
  }
  std::vector<int> compact(1, 0);
  compact.reserve(ap.size());
  std::size_t kept = 0;
  for (int i = 0; i < n; ++i) {
    const auto begin = ai.begin() + ap[i];
    const auto end = ai.begin() + ap[i + 1];
    std::sort(begin, end);
    for (auto it = begin; it != end; ++it) {
      if (it != begin && *it == *(it - 1)) continue;
      ai[kept++] = *it;
    }
    compact.push_back(static_cast<int>(kept));
  }
  ai.resize(kept);
  ap = std::move(compact);

  order_.resize(sizes_.size());
  for (int c = 0; c < n; ++c) order_[c] = c;
  if (!ai.empty()) {  // (AMD refuses a graph without edges: any order is then as good)
    double control[AMD_CONTROL], info[AMD_INFO];
    amd_defaults(control);
    const int status = amd_order(n, ap.data(), ai.data(), order_.data(), control, info);
    if (status != AMD_OK && status != AMD_OK_BUT_JUMBLED)
      throw std::runtime_error("BlockCholesky: AMD failed to order the nodes (status " +
                               std::to_string(status) + ")");
  }
  position_.resize(sizes_.size());
  for (int c = 0; c < n; ++c) position_[order_[c]] = c;

  // The pattern of L by node: column c's nodes below are its own neighbours later in the order
  // and those of its children in the elimination tree (each child's parent is its first node
  // below).
  std::vector<int> child_head(static_cast<std::size_t>(n), -1);
  std::vector<int> child_next(static_cast<std::size_t>(n), -1);
  std::vector<int> mark(static_cast<std::size_t>(n), -1);
  std::vector<int> column;
  below_begin_.assign(1, 0);
  for (int c = 0; c < n; ++c) {
    column.clear();
    const int v = order_[c];
    for (int k = ap[v]; k < ap[v + 1]; ++k) {
      const int r = position_[ai[k]];
      if (r > c && mark[r] != c) {
        mark[r] = c;
        column.push_back(r);
      }
    }
    for (int child = child_head[c]; child >= 0; child = child_next[child]) {
      for (std::size_t e = below_begin_[child]; e < below_begin_[child + 1]; ++e) {
        const int r = below_[e];
        if (r != c && mark[r] != c) {
          mark[r] = c;
          column.push_back(r);
        }
      }
    }
    std::sort(column.begin(), column.end());
    below_.insert(below_.end(), column.begin(), column.end());
    below_begin_.push_back(below_.size());
    if (!column.empty()) {
      const int parent = column.front();
      child_next[c] = child_head[parent];
      child_head[parent] = c;
    }
  }

  // The panels: each column's diagonal square, then its blocks below.
  rows_.resize(sizes_.size());
  panel_.resize(sizes_.size());
  below_row_.resize(below_.size());
  std::size_t values = 0;
  for (int c = 0; c < n; ++c) {
    const int w = sizes_[order_[c]];
    int rows = w;
    for (std::size_t e = below_begin_[c]; e < below_begin_[c + 1]; ++e) {
      below_row_[e] = rows;
      rows += sizes_[order_[below_[e]]];
    }
    rows_[c] = rows;
    panel_[c] = values;
    values += rows * w;
    const double m = rows - w;
    flops_ += w * w * w / 3.0 + m * w * w + 0.5 * m * m * w;
  }
  values_.assign(values, 0.0);

  // Where each column's updates go.
  for (int c = 0; c < n; ++c) {
    const std::size_t b0 = below_begin_[c], b1 = below_begin_[c + 1];
    for (std::size_t a = b0; a < b1; ++a) {
      const int t = below_[a];
      target_.push_back(panel_[t]);  // its diagonal square
      const auto t0 = below_.begin() + below_begin_[t];
      const auto t1 = below_.begin() + below_begin_[t + 1];
      for (std::size_t b = a + 1; b < b1; ++b) {
        const auto found = std::lower_bound(t0, t1, below_[b]);
        if (found == t1 || *found != below_[b])
          throw std::logic_error("BlockCholesky: the elimination tree lost a fill block");
        target_.push_back(panel_[t] + below_row_[found - below_.begin()]);
      }
    }
  }
}

BlockCholesky::Slot BlockCholesky::Locate(int i, int j) const {
  const int ci = position_[i], cj = position_[j];
  if (ci == cj) return {panel_[ci], rows_[ci], false};
  const int column = std::min(ci, cj), row = std::max(ci, cj);
  const auto b0 = below_.begin() + below_begin_[column];
  const auto b1 = below_.begin() + below_begin_[column + 1];
  const auto found = std::lower_bound(b0, b1, row);
  if (found == b1 || *found != row)
    throw std::logic_error("BlockCholesky::Locate: block (" + std::to_string(i) + ", " +
                           std::to_string(j) + ") is not in the pattern");
  return {panel_[column] + below_row_[found - below_.begin()], rows_[column], ci < cj};
}

void BlockCholesky::SetZero() { std::fill(values_.begin(), values_.end(), 0.0); }

bool BlockCholesky::Factorize() {
  Eigen::MatrixXd diagonal, outer;
  std::size_t t = 0;
  for (int c = 0; c < Nodes(); ++c) {
    const int w = sizes_[order_[c]];
    const int rows = rows_[c];
    const int m = rows - w;
    PanelMap panel(values_.data() + panel_[c], rows, w, Eigen::OuterStride<>(rows));
    diagonal = panel.topRows(w);
    const Eigen::LLT<Eigen::MatrixXd> llt(diagonal);
    if (llt.info() != Eigen::Success) return false;
    const auto pivots = llt.matrixLLT().diagonal();
    if (!pivots.allFinite() || (pivots.array() <= 0.0).any()) return false;
    panel.topRows(w) = llt.matrixL();
    if (m == 0) continue;
    auto below = panel.bottomRows(m);
    llt.matrixU().solveInPlace<Eigen::OnTheRight>(below);  // below L_cc^-T
    outer.setZero(m, m);
    outer.selfadjointView<Eigen::Lower>().rankUpdate(below);
    const std::size_t b0 = below_begin_[c], b1 = below_begin_[c + 1];
    for (std::size_t a = b0; a < b1; ++a) {
      const int column = below_[a];
      const int sa = sizes_[order_[column]];
      const int ra = below_row_[a] - w;
      const int stride = rows_[column];
      for (std::size_t b = a; b < b1; ++b) {
        const int sb = sizes_[order_[below_[b]]];
        const int rb = below_row_[b] - w;
        PanelMap into(values_.data() + target_[t++], sb, sa, Eigen::OuterStride<>(stride));
        into -= outer.block(rb, ra, sb, sa);
      }
    }
  }
  return true;
}

void BlockCholesky::Solve(const double* b, double* x) const {
  Eigen::Map<Eigen::VectorXd> y(x, dimension_);
  y = Eigen::Map<const Eigen::VectorXd>(b, dimension_);
  const auto segment = [&](int column) {
    const int node = order_[column];
    return y.segment(offsets_[node], sizes_[node]);
  };
  for (int c = 0; c < Nodes(); ++c) {
    const int w = sizes_[order_[c]];
    const int rows = rows_[c];
    const ConstPanelMap panel(values_.data() + panel_[c], rows, w, Eigen::OuterStride<>(rows));
    auto yc = segment(c);
    panel.topRows(w).triangularView<Eigen::Lower>().solveInPlace(yc);
    for (std::size_t e = below_begin_[c]; e < below_begin_[c + 1]; ++e) {
      auto ye = segment(below_[e]);
      ye.noalias() -= panel.middleRows(below_row_[e], ye.size()) * yc;
    }
  }
  for (int c = Nodes() - 1; c >= 0; --c) {
    const int w = sizes_[order_[c]];
    const int rows = rows_[c];
    const ConstPanelMap panel(values_.data() + panel_[c], rows, w, Eigen::OuterStride<>(rows));
    auto yc = segment(c);
    for (std::size_t e = below_begin_[c]; e < below_begin_[c + 1]; ++e) {
      const auto ye = segment(below_[e]);
      yc.noalias() -= panel.middleRows(below_row_[e], ye.size()).transpose() * ye;
    }
    panel.topRows(w).triangularView<Eigen::Lower>().transpose().solveInPlace(yc);
  }
}

}  // namespace pipeslam
