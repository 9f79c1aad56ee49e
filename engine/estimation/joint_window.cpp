#include "estimation/joint_window.h"

#include <ceres/ceres.h>

#include <Eigen/Eigenvalues>
#include <Eigen/SparseCore>
#include <algorithm>
#include <chrono>
#include <cmath>

#include "estimation/factors/joint_prior_factor.h"
#include "estimation/factors/pipe_axis_factor.h"
#include "estimation/factors/wheel_odometry_factor.h"
#include "estimation/solve_checked.h"

namespace pipeslam {
namespace {

// Eigenvalues below this carry no information (VINS-Mono's marginalisation uses the same).
constexpr double kInformationFloor = 1e-8;

ceres::Problem::Options BorrowingOptions() {
  ceres::Problem::Options o;
  o.manifold_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  return o;
}

}  // namespace

JointWindow::JointWindow(std::vector<RobotGraph*> graphs, int mover_keyframes, int standing_keyframes)
    : graphs_(std::move(graphs)), mover_keyframes_(std::max(2, mover_keyframes)),
      standing_keyframes_(std::max(1, standing_keyframes)) {
  const std::size_t n = graphs_.size();
  first_.assign(n, 0);
  start_prior_left_.assign(n, true);
  scale_prior_left_.assign(n, true);
  held_.assign(n, false);
  ranges_indexed_.assign(n, 0);
  lines_indexed_.assign(n, 0);
}

JointWindow::~JointWindow() = default;

int JointWindow::PriorDimension() const {
  int d = 0;
  for (const PriorState& s : prior_states_) d += s.TangentSize();
  return d;
}

int JointWindow::PriorKeyframes() const {
  return static_cast<int>(std::count_if(prior_states_.begin(), prior_states_.end(),
                                        [](const PriorState& s) { return s.kind == PriorState::kKeyframe; }));
}

int JointWindow::PriorLines() const {
  return static_cast<int>(std::count_if(prior_states_.begin(), prior_states_.end(),
                                        [](const PriorState& s) { return s.kind == PriorState::kLine; }));
}

bool JointWindow::Active(int graph, int keyframe) const {
  return keyframe >= first_[graph] && keyframe < graphs_[graph]->Size();
}

void JointWindow::Index() {
  const auto add = [&](int g, int keyframe, int partner, int partner_keyframe, bool is_line, std::size_t record) {
    Cross c;
    c.owner = g;
    c.owner_keyframe = keyframe;
    c.partner = partner;
    c.partner_keyframe = partner_keyframe;
    c.is_line = is_line;
    c.record = static_cast<int>(record);
    c.consumed = !Active(g, keyframe);  // its keyframe already left: nothing to attach it to
    if (c.consumed) ++dropped_;
    crosses_.push_back(c);
  };
  for (int g = 0; g < static_cast<int>(graphs_.size()); ++g) {
    RobotGraph& graph = *graphs_[g];
    const int other = graphs_.size() > 1 ? 1 - g : g;
    for (; ranges_indexed_[g] < graph.ranges_.size(); ++ranges_indexed_[g]) {
      const auto& r = graph.ranges_[ranges_indexed_[g]];
      // The reference's keyframe standing when it broadcast the pose (as the joint smoothing
      // pairs them).
      add(g, r.keyframe, other, other != g ? graphs_[other]->KeyframeAtOrBefore(r.obs.reference_stamp_s) : -1,
          false, ranges_indexed_[g]);
    }
    for (; lines_indexed_[g] < graph.lines_.size(); ++lines_indexed_[g]) {
      const auto& l = graph.lines_[lines_indexed_[g]];
      add(g, l.keyframe, other, other != g && l.anchor < graphs_[other]->Size() ? l.anchor : -1, true,
          lines_indexed_[g]);
    }
  }
  // Crosses consumed long ago stay in the list only as long as they may still be read.
  if (crosses_.size() > 4096) {
    crosses_.erase(std::remove_if(crosses_.begin(), crosses_.end(), [](const Cross& c) { return c.consumed; }),
                   crosses_.end());
  }
}

std::vector<double*> JointWindow::Blocks(const StateRef& s) const {
  RobotGraph& g = *graphs_[s.graph];
  if (s.kind == Kind::kScale) return {g.odometry_scale_.data()};
  if (s.kind == Kind::kLine) return {g.straights_[s.index].line.data()};
  Keyframe& k = g.keyframes_[s.index];
  return {k.pose.data(), k.speed_bias.data()};
}

void JointWindow::AddState(ceres::Problem& problem, ceres::Manifold* manifold, const StateRef& s) {
  const std::vector<double*> b = Blocks(s);
  if (s.kind == Kind::kKeyframe) {
    problem.AddParameterBlock(b[0], kPoseSize, manifold);
    problem.AddParameterBlock(b[1], kSpeedBiasSize);
  } else if (s.kind == Kind::kScale) {
    problem.AddParameterBlock(b[0], 1);
  } else {
    graphs_[s.graph]->AddStraightBlock(problem, s.index);
  }
}

bool JointWindow::LineGone(int graph, int straight) const {
  return std::find(gone_.begin(), gone_.end(), std::make_pair(graph, straight)) != gone_.end();
}

double* JointWindow::LineBlock(ceres::Problem& problem, int graph, int straight) {
  return graphs_[graph]->AddStraightBlock(problem, straight);
}

void JointWindow::RetireStraight(int graph, int straight) {
  const auto l = std::make_pair(graph, straight);
  if (!LineGone(graph, straight) && std::find(retired_.begin(), retired_.end(), l) == retired_.end()) {
    retired_.push_back(l);
  }
}

bool JointWindow::LineInUse(int graph, int straight) const {
  const RobotGraph& g = *graphs_[graph];
  for (int k = first_[graph]; k < g.Size() && k < static_cast<int>(g.unary_.size()); ++k) {
    for (int i : g.unary_[k].axes) {
      if (g.axes_[i].straight == straight) return true;
    }
  }
  for (const Cross& c : crosses_) {
    if (c.consumed || !c.is_line || c.partner != graph || !Active(c.owner, c.owner_keyframe)) continue;
    if (graphs_[c.owner]->lines_[c.record].straight == straight) return true;
  }
  return false;
}

void JointWindow::AddPrior(ceres::Problem& problem, ceres::Manifold* manifold) {
  if (prior_refs_.empty()) return;
  std::vector<double*> blocks;
  for (const StateRef& s : prior_refs_) {
    AddState(problem, manifold, s);
    const std::vector<double*> b = Blocks(s);
    blocks.insert(blocks.end(), b.begin(), b.end());
  }
  problem.AddResidualBlock(JointPriorFactor::Create(prior_states_, prior_sqrt_information_, prior_offset_),
                           nullptr, blocks);
}

void JointWindow::AddStatePriors(ceres::Problem& problem, int graph, bool with_scale) {
  RobotGraph& g = *graphs_[graph];
  if (start_prior_left_[graph] && first_[graph] == 0) g.AddStartPrior(problem, g.keyframes_[0]);
  if (with_scale && scale_prior_left_[graph]) {
    problem.AddResidualBlock(OdometryScalePrior::Create(g.settings_.odometry_scale_sigma), nullptr,
                             g.odometry_scale_.data());
  }
}

void JointWindow::AddCross(ceres::Problem& problem, ceres::Manifold* manifold, const Cross& c) {
  RobotGraph& owner = *graphs_[c.owner];
  double* self = owner.keyframes_[c.owner_keyframe].pose.data();
  problem.AddParameterBlock(self, kPoseSize, manifold);
  const bool partner_free = c.partner != c.owner && c.partner_keyframe >= 0 && Active(c.partner, c.partner_keyframe);
  if (!c.is_line) {
    auto& r = owner.ranges_[c.record];
    double* other = r.reference_block.data();
    double sigma = std::hypot(owner.settings_.range_sigma_m, owner.settings_.reference_sigma_m);
    if (partner_free) {
      other = graphs_[c.partner]->keyframes_[c.partner_keyframe].pose.data();
      problem.AddParameterBlock(other, kPoseSize, manifold);
      sigma = owner.settings_.range_sigma_m;  // the reference is a state: its own error is in it
    } else {
      problem.AddParameterBlock(other, kPoseSize, manifold);
      problem.SetParameterBlockConstant(other);
    }
    r.AddTo(problem, self, other, sigma, owner.settings_.range_loss_scale);
    return;
  }
  auto& l = owner.lines_[c.record];
  double* anchor = l.anchor_block.data();
  if (partner_free) {
    anchor = graphs_[c.partner]->keyframes_[c.partner_keyframe].pose.data();
    problem.AddParameterBlock(anchor, kPoseSize, manifold);
  } else {
    problem.AddParameterBlock(anchor, kPoseSize, manifold);
    problem.SetParameterBlockConstant(anchor);
  }
  // The straight's line as the state it is, or as it was when this factor was made once the
  // line has left the window.
  double* line = l.line_block.data();
  if (c.partner != c.owner && !LineGone(c.partner, l.straight)) {
    line = LineBlock(problem, c.partner, l.straight);
  } else {
    problem.AddParameterBlock(line, kStraightSize);
    problem.SetParameterBlockConstant(line);
  }
  problem.AddResidualBlock(PipeLineFactor::Create(l.frame, l.sigma_across, l.sigma_up), nullptr,
                           line, anchor, self);
}

void JointWindow::Marginalise(int graph, int count) {
  RobotGraph& g = *graphs_[graph];
  const int k = first_[graph];
  count = std::min(count, g.Size() - 1 - k);
  if (count <= 0) return;
  const int next = k + count;  // the oldest keyframe that stays
  ceres::Problem problem(BorrowingOptions());
  std::unique_ptr<ceres::Manifold> manifold(NewPoseManifold());
  std::vector<StateRef> eliminated;
  for (int j = k; j < next; ++j) {
    eliminated.push_back({Kind::kKeyframe, graph, j});
    AddState(problem, manifold.get(), eliminated.back());
  }
  AddState(problem, manifold.get(), {Kind::kKeyframe, graph, next});

  // What stays: the next keyframe, the prior's states, the other ends of the cross factors,
  // the scale and the lines the factors used.
  const auto leaving = [&](int graph_index, int keyframe) {
    return graph_index == graph && keyframe >= k && keyframe < next;
  };
  std::vector<StateRef> kept;
  const auto keep = [&](const StateRef& s) {
    if (s.kind == Kind::kKeyframe && leaving(s.graph, s.index)) return;
    if (std::find(kept.begin(), kept.end(), s) == kept.end()) kept.push_back(s);
  };
  keep({Kind::kKeyframe, graph, next});
  for (const StateRef& s : prior_refs_) keep(s);
  const StateRef scale{Kind::kScale, graph, 0};
  bool scale_in = std::find(prior_refs_.begin(), prior_refs_.end(), scale) != prior_refs_.end();
  for (int j = k; j < next; ++j) scale_in = scale_in || !g.links_[j].stationary;
  if (scale_in) keep(scale);

  AddPrior(problem, manifold.get());
  for (int j = k; j < next; ++j)
    g.AddLink(problem, g.links_[j], g.keyframes_[j], g.keyframes_[j + 1]);
  AddStatePriors(problem, graph, scale_in);
  for (int j = k; j < next; ++j) {
    g.AddUnaryFactors(problem, j, g.keyframes_[j], manifold.get(), false, -1);
    if (j < static_cast<int>(g.unary_.size())) {
      for (int i : g.unary_[j].axes) keep({Kind::kLine, graph, g.axes_[i].straight});
    }
  }
  std::vector<Cross*> touching;
  for (Cross& c : crosses_) {
    if (c.consumed) continue;
    const bool owns = c.owner == graph && leaving(graph, c.owner_keyframe);
    const bool anchors =
        c.partner == graph && c.partner != c.owner && leaving(graph, c.partner_keyframe);
    if (!owns && !anchors) continue;
    if (anchors && !Active(c.owner, c.owner_keyframe)) continue;
    touching.push_back(&c);
    AddCross(problem, manifold.get(), c);
    if (owns && c.partner != c.owner && c.partner_keyframe >= 0 && Active(c.partner, c.partner_keyframe)) {
      keep({Kind::kKeyframe, c.partner, c.partner_keyframe});
    }
    if (anchors) keep({Kind::kKeyframe, c.owner, c.owner_keyframe});
    if (c.is_line) {
      const int straight = graphs_[c.owner]->lines_[c.record].straight;
      if (c.partner != c.owner && !LineGone(c.partner, straight)) keep({Kind::kLine, c.partner, straight});
    }
  }
  // A cross factor's other end brings its pose only; its speed/bias joins the prior too.
  for (const StateRef& s : kept) AddState(problem, manifold.get(), s);
  const bool ok = Eliminate(problem, eliminated, kept);
  for (Cross* c : touching) c->consumed = true;
  if (k == 0) start_prior_left_[graph] = false;
  if (scale_in) scale_prior_left_[graph] = false;
  first_[graph] = next;
  if (!ok) {
    // Nothing to marginalise with: the window holds the oldest keyframe fixed until a later
    // marginalisation succeeds (the information of what left is lost, and counted).
    ++fallbacks_;
    held_[graph] = true;
    prior_refs_.clear();
    prior_states_.clear();
    return;
  }
  held_[graph] = false;
}

void JointWindow::MarginaliseRetiredLines() {
  for (auto it = retired_.begin(); it != retired_.end();) {
    const StateRef line{Kind::kLine, it->first, it->second};
    if (LineInUse(line.graph, line.index)) {
      ++it;
      continue;
    }
    const auto in_prior = std::find(prior_refs_.begin(), prior_refs_.end(), line);
    if (in_prior != prior_refs_.end()) {
      ceres::Problem problem(BorrowingOptions());
      std::unique_ptr<ceres::Manifold> manifold(NewPoseManifold());
      std::vector<StateRef> kept;
      for (const StateRef& s : prior_refs_) {
        if (!(s == line)) kept.push_back(s);
      }
      AddPrior(problem, manifold.get());
      if (!Eliminate(problem, {line}, kept)) {
        ++fallbacks_;
        prior_refs_.clear();
        prior_states_.clear();
      }
    }
    gone_.push_back(*it);
    it = retired_.erase(it);
  }
}

bool JointWindow::Eliminate(ceres::Problem& problem, const std::vector<StateRef>& eliminated,
                            const std::vector<StateRef>& kept) {
  ceres::Problem::EvaluateOptions evaluate;
  std::vector<PriorState> states;
  std::vector<int> rotation_columns, eliminated_sizes;
  int columns = 0, m = 0;
  const auto list = [&](const StateRef& s, bool is_kept) {
    const std::vector<double*> b = Blocks(s);
    evaluate.parameter_blocks.insert(evaluate.parameter_blocks.end(), b.begin(), b.end());
    PriorState st;
    if (s.kind == Kind::kScale) {
      st.kind = PriorState::kScale;
      st.scale = *b[0];
    } else if (s.kind == Kind::kLine) {
      st.kind = PriorState::kLine;
      st.line = graphs_[s.graph]->straights_[s.index].line;
      st.line_first_free = graphs_[s.graph]->settings_.wall_offset ? 0 : 2;
    } else {
      const Keyframe& kf = graphs_[s.graph]->keyframes_[s.index];
      st.pose = kf.pose;
      st.speed_bias = kf.speed_bias;
      rotation_columns.push_back(columns + 3);
    }
    columns += st.TangentSize();
    if (is_kept) {
      states.push_back(st);
    } else {
      m += st.TangentSize();
      eliminated_sizes.push_back(st.TangentSize());
    }
  };
  for (const StateRef& s : eliminated) list(s, false);
  for (const StateRef& s : kept) list(s, true);
  for (double* b : evaluate.parameter_blocks) {
    if (problem.IsParameterBlockConstant(b)) problem.SetParameterBlockVariable(b);
  }
  // Blocks the factors use that are neither eliminated nor kept (old lines and anchors) are
  // held where they are: the evaluation lists only the states.
  double cost = 0.0;
  std::vector<double> residuals;
  ceres::CRSMatrix crs;
  if (!problem.Evaluate(evaluate, &cost, &residuals, nullptr, &crs) || crs.num_cols != columns)
    return false;
  // Ceres' quaternion tangent is half the rotation vector; the prior's residual uses the full
  // angle.
  Eigen::VectorXd column_scale = Eigen::VectorXd::Ones(columns);
  for (int c : rotation_columns) column_scale.segment<3>(c).setConstant(0.5);
  std::vector<Eigen::Triplet<double>> entries;
  entries.reserve(crs.values.size());
  for (int row = 0; row < crs.num_rows; ++row) {
    for (int i = crs.rows[row]; i < crs.rows[row + 1]; ++i) {
      if (!std::isfinite(crs.values[i])) return false;
      entries.emplace_back(row, crs.cols[i], crs.values[i] * column_scale[crs.cols[i]]);
    }
  }
  for (double v : residuals) {
    if (!std::isfinite(v)) return false;
  }
  Eigen::SparseMatrix<double> J(crs.num_rows, columns);
  J.setFromTriplets(entries.begin(), entries.end());
  const Eigen::Map<const Eigen::VectorXd> r(residuals.data(), static_cast<Eigen::Index>(residuals.size()));
  Eigen::MatrixXd H = Eigen::MatrixXd(J.transpose() * J);
  Eigen::VectorXd grad = J.transpose() * r;
  // Schur complement onto the kept states, one eliminated state at a time (in the order
  // given: a chain's oldest keyframe first, so each step touches only what the chain links it
  // to), with a pseudo-inverse of that state's block (directions nothing observed carry
  // nothing). Only the rows the state couples to change.
  const Eigen::Index n = columns - m;
  Eigen::Index begin = 0;
  for (const int size : eliminated_sizes) {
    const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> block(H.block(begin, begin, size, size));
    const Eigen::VectorXd inv = (block.eigenvalues().array() > kInformationFloor)
                                    .select(block.eigenvalues().cwiseInverse().array(), 0.0);
    const Eigen::MatrixXd block_inv =
        block.eigenvectors() * inv.asDiagonal() * block.eigenvectors().transpose();
    std::vector<Eigen::Index> coupled;
    for (Eigen::Index i = begin + size; i < columns; ++i) {
      if (H.block(i, begin, 1, size).cwiseAbs().maxCoeff() > 0.0) coupled.push_back(i);
    }
    if (!coupled.empty()) {
      const Eigen::MatrixXd cross = H(coupled, Eigen::seqN(begin, size));
      const Eigen::MatrixXd gain = cross * block_inv;
      H(coupled, coupled) -= gain * cross.transpose();
      grad(coupled) -= gain * grad.segment(begin, size);
    }
    begin += size;
  }
  Eigen::MatrixXd information = H.bottomRightCorner(n, n);
  information = (0.5 * (information + information.transpose())).eval();
  const Eigen::VectorXd gradient = grad.tail(n);
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> kk(information);
  std::vector<int> rows;
  for (Eigen::Index i = 0; i < n; ++i) {
    if (kk.eigenvalues()[i] > kInformationFloor) rows.push_back(static_cast<int>(i));
  }
  Eigen::MatrixXd S(rows.size(), n);
  Eigen::VectorXd b(rows.size());
  for (std::size_t i = 0; i < rows.size(); ++i) {
    const double lambda = kk.eigenvalues()[rows[i]];
    const Eigen::VectorXd v = kk.eigenvectors().col(rows[i]);
    S.row(i) = std::sqrt(lambda) * v.transpose();
    b[i] = v.dot(gradient) / std::sqrt(lambda);
  }
  prior_refs_ = kept;
  prior_states_ = std::move(states);
  prior_sqrt_information_ = std::move(S);
  prior_offset_ = std::move(b);
  return true;
}

bool JointWindow::BuildWindow(ceres::Problem& problem, ceres::Manifold* manifold, SolveReport* report) {
  for (int gi = 0; gi < static_cast<int>(graphs_.size()); ++gi) {
    RobotGraph& g = *graphs_[gi];
    for (int k = first_[gi]; k + 1 < g.Size(); ++k) {
      const RobotGraph::Link& link = g.links_[k];
      if (link.pre->DeltaTime() <= 0.0 && link.travel_m <= 0.0 && !link.stationary) {
        report->usable = false;
        report->degenerate = true;
        report->message = "keyframe " + std::to_string(k + 1) + " is not constrained by any measurement";
        return false;
      }
    }
  }
  AddPrior(problem, manifold);
  for (int gi = 0; gi < static_cast<int>(graphs_.size()); ++gi) {
    RobotGraph& g = *graphs_[gi];
    for (int k = first_[gi]; k < g.Size(); ++k) {
      problem.AddParameterBlock(g.keyframes_[k].pose.data(), kPoseSize, manifold);
      problem.AddParameterBlock(g.keyframes_[k].speed_bias.data(), kSpeedBiasSize);
    }
    if (held_[gi]) {
      problem.SetParameterBlockConstant(g.keyframes_[first_[gi]].pose.data());
      problem.SetParameterBlockConstant(g.keyframes_[first_[gi]].speed_bias.data());
    }
    for (int k = first_[gi]; k + 1 < g.Size(); ++k) g.AddLink(problem, g.links_[k], g.keyframes_[k], g.keyframes_[k + 1]);
    AddStatePriors(problem, gi, problem.HasParameterBlock(g.odometry_scale_.data()));
    for (int k = first_[gi]; k < g.Size(); ++k) {
      g.AddUnaryFactors(problem, k, g.keyframes_[k], manifold, false, -1);
    }
  }
  for (const Cross& c : crosses_) {
    if (!c.consumed && Active(c.owner, c.owner_keyframe)) AddCross(problem, manifold, c);
  }
  return true;
}

SolveReport JointWindow::Solve(int mover, bool with_covariance) {
  const SolveStart start = SolveStart::Now();
  Index();
  for (int g = 0; g < static_cast<int>(graphs_.size()); ++g) {
    const int keep = g == mover ? mover_keyframes_ : standing_keyframes_;
    const int leaving = graphs_[g]->Size() - first_[g] - keep;
    if (leaving > 0) Marginalise(g, leaving);
  }
  MarginaliseRetiredLines();
  ceres::Problem problem(BorrowingOptions());
  std::unique_ptr<ceres::Manifold> manifold(NewPoseManifold());
  SolveReport report;
  if (!BuildWindow(problem, manifold.get(), &report)) return report;
  std::vector<std::pair<std::vector<Keyframe>*, int>> blocks;
  std::vector<std::vector<std::array<double, 4>>> lines;
  std::vector<double> scales;
  for (int g = 0; g < static_cast<int>(graphs_.size()); ++g) {
    blocks.emplace_back(&graphs_[g]->keyframes_, first_[g]);
    lines.push_back(graphs_[g]->StraightLines());
    scales.push_back(graphs_[g]->odometry_scale_[0]);
  }
  SolveLimits limits;
  limits.max_iterations = graphs_[mover]->settings_.max_iterations_window;
  limits.sparse = true;
  SolveReport solved = SolveChecked(problem, blocks, limits, start);
  if (!solved.usable) {
    for (int g = 0; g < static_cast<int>(graphs_.size()); ++g) {
      graphs_[g]->RestoreStraightLines(lines[g]);
      graphs_[g]->odometry_scale_[0] = scales[g];
    }
    return solved;
  }
  Eigen::Matrix<double, 6, 6> cov;
  if (with_covariance && PoseCovariance(problem, graphs_[mover]->keyframes_.back().pose.data(), &cov)) {
    solved.newest_position_covariance = cov.topLeftCorner<3, 3>();
  }
  return solved;
}

bool JointWindow::KeyframeCovariance(int graph, int keyframe, Eigen::Matrix<double, 6, 6>* out) {
  if (!Active(graph, keyframe)) return false;
  ceres::Problem problem(BorrowingOptions());
  std::unique_ptr<ceres::Manifold> manifold(NewPoseManifold());
  SolveReport report;
  if (!BuildWindow(problem, manifold.get(), &report)) return false;
  Eigen::Matrix<double, 6, 6> cov;
  if (!PoseCovariance(problem, graphs_[graph]->keyframes_[keyframe].pose.data(), &cov)) return false;
  *out = cov;
  // Ceres' rotation tangent is half the angle: the full angle's covariance is four times it.
  out->block<3, 3>(3, 3) *= 4.0;
  out->block<3, 3>(0, 3) *= 2.0;
  out->block<3, 3>(3, 0) *= 2.0;
  return true;
}

}  // namespace pipeslam
