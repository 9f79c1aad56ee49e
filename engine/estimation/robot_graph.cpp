#include "estimation/robot_graph.h"

#include <ceres/ceres.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>

#include "estimation/factors/attitude_factor.h"
#include "estimation/factors/bias_process_factor.h"
#include "estimation/factors/gps_factor.h"
#include "estimation/factors/imu_factor.h"
#include "estimation/factors/marginal_prior_factor.h"
#include "estimation/factors/pipe_axis_factor.h"
#include "estimation/factors/range_factor.h"
#include "estimation/factors/standstill_factor.h"
#include "estimation/factors/state_prior_factor.h"
#include "estimation/factors/wheel_odometry_factor.h"
#include "estimation/solve_checked.h"

namespace pipeslam {
namespace {

std::array<double, 7> Block(const Pose3& p) {
  const auto& t = p.world_p_body;
  const auto& q = p.world_q_body;
  return {t.x(), t.y(), t.z(), q.x(), q.y(), q.z(), q.w()};
}

}  // namespace

Pose3 Keyframe::Pose() const {
  Pose3 p;
  p.world_p_body = {pose[0], pose[1], pose[2]};
  p.world_q_body = Eigen::Quaterniond(pose[6], pose[3], pose[4], pose[5]).normalized();
  return p;
}

void Keyframe::SetPose(const Pose3& p) { pose = Block(p); }

RobotGraph::RobotGraph(const StampedPose& initial, const GraphSettings& settings,
                       const ImuNoise& noise)
    : settings_(settings), noise_(noise) {
  Keyframe k;
  k.stamp_s = initial.stamp_s;
  k.SetPose(initial.pose);
  keyframes_.push_back(k);
  prior_pose_ = k.pose;
}

void RobotGraph::AddKeyframe(double stamp_s, std::shared_ptr<const ImuPreintegration> pre,
                             const Eigen::Vector3d& displacement_in_previous, double travel_m,
                             bool stationary) {
  const Keyframe& prev = keyframes_.back();
  // Initial guess: the previous state moved by the pre-integrated IMU and the wheels.
  const Pose3 prev_pose = prev.Pose();
  const Eigen::Vector3d bg(prev.speed_bias[3], prev.speed_bias[4], prev.speed_bias[5]);
  Keyframe k = prev;
  k.stamp_s = stamp_s;
  Pose3 guess;
  guess.world_q_body =
      Eigen::Quaterniond(prev_pose.world_q_body.toRotationMatrix() * pre->CorrectedDeltaR(bg)).normalized();
  guess.world_p_body = prev_pose.world_p_body + prev_pose.world_q_body * displacement_in_previous;
  k.SetPose(guess);
  const double dt = std::max(1e-6, pre->DeltaTime());
  const Eigen::Vector3d v = stationary ? Eigen::Vector3d::Zero()
                                       : Eigen::Vector3d((guess.world_p_body - prev_pose.world_p_body) / dt);
  for (int i = 0; i < 3; ++i) k.speed_bias[i] = v[i];
  keyframes_.push_back(k);
  links_.push_back({std::move(pre), displacement_in_previous, travel_m, stationary});
}

bool RobotGraph::AddRange(int keyframe, const RangeObservation& obs,
                          const Eigen::Vector3d& body_p_pivot, const RangeTarget& target) {
  const std::array<double, 7> self = keyframes_[keyframe].pose;
  const std::array<double, 7> reference = Block(obs.reference);
  // The mover's lever: the Leader's pivot, or the Follower's body origin, where it was then.
  const Eigen::Vector3d pivot =
      obs.this_is_leader ? Eigen::Vector3d(obs.mover_q * body_p_pivot + obs.mover_p) : body_p_pivot;
  const Eigen::Vector3d centre = obs.this_is_leader ? Eigen::Vector3d::Zero() : obs.mover_p;
  const double predicted =
      obs.this_is_leader ? PredictedRange(self.data(), reference.data(), pivot, target, centre)
                         : PredictedRange(reference.data(), self.data(), pivot, target, centre);
  // Only a range the two estimates cannot possibly explain is dropped here; echoes and
  // outliers are gated earlier, against the mover's own travel.
  if (std::abs(predicted - obs.range_m) > settings_.range_gate_absolute_m) {
    ++ranges_gated_;
    return false;
  }
  UnaryAt(keyframe).ranges.push_back(static_cast<int>(ranges_.size()));
  ranges_.push_back({keyframe, obs, pivot, centre, target, reference});
  return true;
}

void RobotGraph::AddGps(int keyframe, const GpsFix& fix, const Eigen::Vector3d& body_p_antenna,
                        double extra_sigma_m) {
  UnaryAt(keyframe).gps.push_back(static_cast<int>(gps_.size()));
  gps_.push_back({keyframe, fix, body_p_antenna, extra_sigma_m});
}

void RobotGraph::AddAttitude(int keyframe, const Eigen::Quaterniond& world_q_body, double sigma_rad) {
  UnaryAt(keyframe).attitudes.push_back(static_cast<int>(attitudes_.size()));
  attitudes_.push_back({keyframe, world_q_body, sigma_rad});
}

int RobotGraph::AddStraight(int keyframe, const Eigen::Vector3d& axis, const Eigen::Vector3d& point) {
  const Pose3 pose = keyframes_[keyframe].Pose();
  StraightRecord s;
  s.first_keyframe = keyframe;
  s.frame = StraightFrame::Through(pose.world_p_body + pose.world_q_body * point, pose.world_q_body * axis);
  straights_.push_back(s);
  return static_cast<int>(straights_.size()) - 1;
}

void RobotGraph::AddPipeAxis(int keyframe, int straight, const Eigen::Vector3d& axis,
                             const Eigen::Vector3d& point, double sigma_dir_rad,
                             double sigma_dir_up_rad, double sigma_off_m) {
  UnaryAt(keyframe).axes.push_back(static_cast<int>(axes_.size()));
  axes_.push_back({keyframe, straight, axis, point, sigma_dir_rad, sigma_dir_up_rad, sigma_off_m});
}

void RobotGraph::AddPipeLine(int keyframe, int anchor, const Pose3& anchor_pose, int straight,
                             const StraightFrame& frame, const std::array<double, 4>& line,
                             double sigma_across_m, double sigma_up_m) {
  UnaryAt(keyframe).lines.push_back(static_cast<int>(lines_.size()));
  lines_.push_back({keyframe, anchor, straight, Block(anchor_pose), frame, line, sigma_across_m, sigma_up_m});
}

std::pair<Eigen::Vector3d, Eigen::Vector3d> RobotGraph::StraightInWorld(int straight) const {
  const StraightRecord& s = straights_[straight];
  Eigen::Vector3d x, d;
  s.frame.Line(s.line.data(), &x, &d);
  return {d, x};
}

std::vector<double> RobotGraph::StandstillRotationResiduals() const {
  std::vector<double> out;
  for (std::size_t k = 0; k < links_.size(); ++k) {
    if (!links_[k].stationary) continue;
    const Keyframe& a = keyframes_[k];
    const Keyframe& b = keyframes_[k + 1];
    const Eigen::Vector3d bg(a.speed_bias[3], a.speed_bias[4], a.speed_bias[5]);
    const Eigen::Matrix3d predicted = links_[k].pre->CorrectedDeltaR(bg);
    const Eigen::Matrix3d relative =
        (a.Pose().world_q_body.conjugate() * b.Pose().world_q_body).toRotationMatrix();
    out.push_back(LogSO3(predicted.transpose() * relative).norm());
  }
  return out;
}

Eigen::Matrix<double, 15, 15> RobotGraph::MarginalInformation() const {
  return marginal_.sqrt_information.transpose() * marginal_.sqrt_information;
}

SolveReport RobotGraph::SolveWindow(bool with_covariance) {
  const int first = std::max(0, Size() - settings_.window_keyframes);
  const SolveReport report = Solve(first, settings_.max_iterations_window, false, with_covariance);
  // The next window starts one keyframe later: prepare the prior it will carry.
  const int next_first = std::max(0, Size() + 1 - settings_.window_keyframes);
  if (next_first > 0 && next_first != marginal_.keyframe) UpdateMarginal(next_first);
  return report;
}

void RobotGraph::AddStartPrior(ceres::Problem& problem, Keyframe& k0, bool bias_by_process) const {
  Eigen::Matrix<double, 15, 1> inv;
  inv << Eigen::Vector3d::Constant(1.0 / settings_.prior_position_sigma_m),
      Eigen::Vector3d::Constant(1.0 / settings_.prior_rotation_sigma_rad),
      Eigen::Vector3d::Constant(1.0 / settings_.prior_velocity_sigma_m_s),
      Eigen::Vector3d::Constant(1.0 / settings_.prior_gyro_bias_sigma),
      Eigen::Vector3d::Constant(1.0 / settings_.prior_accel_bias_sigma);
  if (bias_by_process) {
    // The start's biases: the turn-on constant plus the in-run part in its steady state (the
    // same Gaussian as the prior's, split in two).
    inv.tail<6>().setZero();
    problem.AddResidualBlock(new BiasStartFactor(settings_.bias_process), nullptr,
                             k0.speed_bias.data(), turn_on_bias_.data());
    problem.AddResidualBlock(new TurnOnBiasPrior(settings_.bias_process), nullptr,
                             turn_on_bias_.data());
  }
  problem.AddResidualBlock(StatePriorFactor::Create(prior_pose_, prior_speed_bias_, inv), nullptr,
                           k0.pose.data(), k0.speed_bias.data());
}

void RobotGraph::AddMarginalPrior(ceres::Problem& problem, Keyframe& k) const {
  problem.AddResidualBlock(MarginalPriorFactor::Create(marginal_.pose, marginal_.speed_bias,
                                                       marginal_.sqrt_information, marginal_.offset),
                           nullptr, k.pose.data(), k.speed_bias.data());
}

void RobotGraph::AddUnaryFactors(ceres::Problem& problem, int k, Keyframe& kf,
                                 ceres::Manifold* manifold, bool with_ranges, int first) {
  if (k >= static_cast<int>(unary_.size())) return;
  const Unary& u = unary_[k];
  for (int i : u.axes) {
    const AxisRecord& a = axes_[i];
    StraightRecord& straight = straights_[a.straight];
    // The line is free where every sweep of it is in the problem; a window that holds only
    // its latest sweeps takes it as the older ones left it.
    double* line = AddStraightBlock(problem, a.straight);
    if (straight.first_keyframe < first) problem.SetParameterBlockConstant(line);
    problem.AddResidualBlock(
        PipeAxisFactor::Create(straight.frame, a.axis, a.point, a.sigma_dir, a.sigma_dir_up,
                               settings_.wall_offset ? a.sigma_off : 0.0),
        nullptr, line, kf.pose.data());
  }
  if (with_ranges) {
    for (int i : u.lines) {
      LineRecord& l = lines_[i];
      problem.AddParameterBlock(l.anchor_block.data(), kPoseSize, manifold);
      problem.SetParameterBlockConstant(l.anchor_block.data());
      problem.AddParameterBlock(l.line_block.data(), kStraightSize);
      problem.SetParameterBlockConstant(l.line_block.data());
      problem.AddResidualBlock(PipeLineFactor::Create(l.frame, l.sigma_across, l.sigma_up), nullptr,
                               l.line_block.data(), l.anchor_block.data(), kf.pose.data());
    }
  }
  if (with_ranges) {
    const double sigma = std::hypot(settings_.range_sigma_m, settings_.reference_sigma_m);
    for (int i : u.ranges) {
      RangeRecord& r = ranges_[i];
      double* ref = r.reference_block.data();
      problem.AddParameterBlock(ref, kPoseSize, manifold);
      problem.SetParameterBlockConstant(ref);
      r.AddTo(problem, kf.pose.data(), ref, sigma, settings_.range_loss_scale);
    }
  }
  for (int i : u.gps) {
    const GpsRecord& g = gps_[i];
    problem.AddResidualBlock(
        GpsFactor::Create(g.fix.world_p_antenna, g.lever, std::hypot(g.fix.sigma_horizontal_m, g.extra_sigma_m),
                          std::hypot(g.fix.sigma_vertical_m, g.extra_sigma_m)),
        nullptr, kf.pose.data());
  }
  for (int i : u.attitudes) {
    const AttitudeRecord& a = attitudes_[i];
    problem.AddResidualBlock(AttitudeFactor::Create(a.world_q_body, a.sigma_rad), nullptr,
                             kf.pose.data());
  }
}

RobotGraph::Unary& RobotGraph::UnaryAt(int keyframe) {
  if (keyframe >= static_cast<int>(unary_.size())) unary_.resize(keyframe + 1);
  return unary_[keyframe];
}

WheelSigmas WheelOdometrySigmas(const GraphSettings& settings, double travel_m, double turn_rad) {
  const double travel = std::max(travel_m, 1e-4);
  double along = settings.odometry_sigma_per_sqrt_m * settings.odometry_sigma_per_sqrt_m * travel;
  double sideways = settings.odometry_sideways_sigma_m * settings.odometry_sideways_sigma_m;
  const bool turning = turn_rad > settings.odometry_turn_rad_per_m * travel;
  if (turning) along += std::pow(settings.odometry_turn_sigma_ratio * travel, 2);
  // What a bend puts sideways (its slip turned by the link's turn, its kinematics) is the same
  // on each of its links: the bend's slip is one ratio for the whole bend
  // (sim/sensors/slip_model.cpp draws it on entering). Counted as independent per link it would
  // be sqrt(N) too small over the bend's N links, and the wheels would outvote the gyro on the
  // heading out of the bend. N from this link's turn and a nominal bend.
  const double links = turning ? std::max(1.0, settings.odometry_nominal_bend_rad / turn_rad) : 1.0;
  sideways += std::pow(settings.odometry_sideways_turn_ratio * travel * turn_rad, 2) * links;
  return {std::sqrt(along), std::sqrt(sideways)};
}

void RobotGraph::AddLink(ceres::Problem& problem, const Link& link, Keyframe& a, Keyframe& b,
                         bool bias_by_process) const {
  problem.AddResidualBlock(ImuFactor::Create(link.pre, !bias_by_process), nullptr, a.pose.data(),
                           a.speed_bias.data(), b.pose.data(), b.speed_bias.data());
  if (bias_by_process) {
    problem.AddResidualBlock(
        new GaussMarkovBiasFactor(settings_.bias_process, link.pre->DeltaTime()), nullptr,
        a.speed_bias.data(), b.speed_bias.data(), turn_on_bias_.data());
  }
  if (link.stationary) {
    problem.AddResidualBlock(StandstillFactor::Create(settings_.standstill_sigma_m,
                                                      settings_.standstill_rotation_sigma_rad,
                                                      settings_.prior_velocity_sigma_m_s),
                             nullptr, a.pose.data(), b.pose.data(), b.speed_bias.data());
    return;
  }
  const WheelSigmas sigma = WheelOdometrySigmas(settings_, link.travel_m, LogSO3(link.pre->DeltaR()).norm());
  Eigen::Matrix3d s = Eigen::Matrix3d::Zero();
  s(0, 0) = 1.0 / sigma.along_m;
  s(1, 1) = s(2, 2) = 1.0 / sigma.sideways_m;
  problem.AddResidualBlock(WheelOdometryFactor::Create(link.displacement, s), nullptr,
                           a.pose.data(), b.pose.data(), odometry_scale_.data());
}

void RobotGraph::HoldOrEstimateOdometryScale(ceres::Problem& problem, bool estimate) const {
  double* k = odometry_scale_.data();
  if (!problem.HasParameterBlock(k)) return;
  if (!estimate) {
    problem.SetParameterBlockConstant(k);
    return;
  }
  problem.AddResidualBlock(OdometryScalePrior::Create(settings_.odometry_scale_sigma), nullptr, k);
}

void RobotGraph::UpdateMarginal(int k) {
  ceres::Problem::Options problem_options;
  problem_options.manifold_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  ceres::Problem problem(problem_options);
  std::unique_ptr<ceres::Manifold> manifold(NewPoseManifold());
  // Work on copies: computing the marginal must not move the estimates.
  Keyframe a = keyframes_[k - 1], b = keyframes_[k];
  problem.AddParameterBlock(a.pose.data(), kPoseSize, manifold.get());
  problem.AddParameterBlock(a.speed_bias.data(), kSpeedBiasSize);
  problem.AddParameterBlock(b.pose.data(), kPoseSize, manifold.get());
  problem.AddParameterBlock(b.speed_bias.data(), kSpeedBiasSize);
  if (k - 1 == 0) {
    AddStartPrior(problem, a);
  } else if (marginal_.keyframe == k - 1) {
    AddMarginalPrior(problem, a);
  } else {
    marginal_.keyframe = -1;  // the chain of priors is broken; windows fall back to fixing
    return;
  }
  AddLink(problem, links_[k - 1], a, b);
  AddUnaryFactors(problem, k - 1, a, manifold.get(), true, k - 1);
  HoldOrEstimateOdometryScale(problem, false);

  // Linearise every factor at the current estimate: J in Ceres' tangent spaces (robust losses
  // applied), in the order [a pose, a speed/bias, b pose, b speed/bias].
  ceres::Problem::EvaluateOptions evaluate;
  evaluate.parameter_blocks = {a.pose.data(), a.speed_bias.data(), b.pose.data(), b.speed_bias.data()};
  double cost = 0.0;
  std::vector<double> residuals;
  ceres::CRSMatrix crs;
  if (!problem.Evaluate(evaluate, &cost, &residuals, nullptr, &crs)) {
    marginal_.keyframe = -1;
    return;
  }
  Eigen::MatrixXd J = Eigen::MatrixXd::Zero(crs.num_rows, crs.num_cols);
  for (int row = 0; row < crs.num_rows; ++row) {
    for (int i = crs.rows[row]; i < crs.rows[row + 1]; ++i) J(row, crs.cols[i]) = crs.values[i];
  }
  // Ceres' quaternion tangent is half the rotation vector (Plus multiplies by
  // [cos|d|, sin|d| d/|d|], a rotation by 2|d|); the prior's residual uses the full angle.
  J.middleCols<3>(3) *= 0.5;
  J.middleCols<3>(18) *= 0.5;
  const Eigen::Map<const Eigen::VectorXd> r(residuals.data(), static_cast<Eigen::Index>(residuals.size()));
  const Eigen::Matrix<double, 30, 30> H = J.transpose() * J;
  const Eigen::Matrix<double, 30, 1> g = J.transpose() * r;
  // Schur complement onto b: H_bb - H_ba H_aa^-1 H_ab, g_b - H_ba H_aa^-1 g_a.
  const Eigen::LDLT<Eigen::Matrix<double, 15, 15>> aa(H.topLeftCorner<15, 15>());
  if (aa.info() != Eigen::Success || !aa.isPositive()) {
    marginal_.keyframe = -1;
    return;
  }
  const Eigen::Matrix<double, 15, 15> H_ba = H.bottomLeftCorner<15, 15>();
  const Eigen::Matrix<double, 15, 15> information =
      H.bottomRightCorner<15, 15>() - H_ba * aa.solve(H_ba.transpose());
  const Eigen::Matrix<double, 15, 1> gradient = g.tail<15>() - H_ba * aa.solve(g.head<15>());
  const Eigen::LLT<Eigen::Matrix<double, 15, 15>> llt(0.5 * (information + information.transpose()));
  if (llt.info() != Eigen::Success) {
    marginal_.keyframe = -1;
    return;
  }
  const Eigen::Matrix<double, 15, 15> S = llt.matrixU();
  marginal_.keyframe = k;
  marginal_.pose = keyframes_[k].pose;
  marginal_.speed_bias = keyframes_[k].speed_bias;
  marginal_.sqrt_information = S;
  marginal_.offset = S.transpose().triangularView<Eigen::Lower>().solve(gradient);
}

SolveReport RobotGraph::SolveAll() {
  BendTowardsFixes();
  const std::vector<Keyframe> start = keyframes_;
  const auto lines = StraightLines();
  const double scale = odometry_scale_[0];
  const auto turn_on = turn_on_bias_;
  const bool turn_on_estimated = turn_on_bias_estimated_;
  // A chain hundreds of metres off its far fix can stretch its wheels to meet it instead of
  // turning, to a scale hundreds of times the tyres' tolerance (the README has the kunming
  // case). Such a solution is refused: from the same start, solved first with the scale held,
  // then freed from there. The free solve is given up as soon as its scale is past the bound
  // (kunming's baseline: 50 iterations of 0.35 s that were thrown away).
  const double limit = kScaleBasinSigmas * settings_.odometry_scale_sigma;
  bool ran_away = false;  // Ceres puts the blocks back when a solve is abandoned
  SolveReport free = Solve(0, settings_.max_iterations_full, true, false,
                           [&] { return ran_away = std::abs(odometry_scale_[0]) > limit; });
  const double reached = ran_away ? limit : odometry_scale_[0];
  if (!ran_away && !(std::abs(odometry_scale_[0]) > limit)) return free;
  char why[160];
  std::snprintf(why, sizeof(why),
                "the wheels' scale error went past %.4f (%.0f sigma) after %d iterations; solved "
                "again with it held first",
                std::abs(reached), kScaleBasinSigmas, free.iterations);
  keyframes_ = start;
  RestoreStraightLines(lines);
  odometry_scale_[0] = scale;
  turn_on_bias_ = turn_on;
  turn_on_bias_estimated_ = turn_on_estimated;
  estimate_scale_ = false;
  const SolveReport held = Solve(0, settings_.max_iterations_full, true);
  estimate_scale_ = true;
  SolveReport freed = Solve(0, settings_.max_iterations_full, true);
  for (const SolveReport* r : {static_cast<const SolveReport*>(&free), &held}) {
    freed.iterations += r->iterations;
    freed.seconds += r->seconds;
    freed.preprocessor_s += r->preprocessor_s;
    freed.residual_s += r->residual_s;
    freed.jacobian_s += r->jacobian_s;
    freed.linear_solver_s += r->linear_solver_s;
  }
  if (freed.usable) freed.message = why;
  return freed;
}

namespace {

// The chain re-driven from keyframe a's position on its wheels (each link's displacement in
// its start keyframe's estimated orientation), turned about the vertical by
// psi(t) = rate * (t - t_a): the position reached at keyframe `until`. The window's fixes may
// have pulled the newest keyframes onto the fix with a jump before them; the wheels have none.
Eigen::Vector3d WheelStep(const Keyframe& i, const Eigen::Vector3d& displacement, bool stationary) {
  if (stationary) return Eigen::Vector3d::Zero();
  return i.Pose().world_q_body * displacement;
}

double Bearing(const Eigen::Vector3d& v) { return std::atan2(v.y(), v.x()); }

double WrapAngle(double a) { return std::remainder(a, 2.0 * M_PI); }

}  // namespace

double RobotGraph::BendTowardsFixes() {
  if (gps_.size() < 2) return 0.0;
  int a = gps_.front().keyframe, m = gps_.front().keyframe;
  const GpsRecord* last = &gps_.front();
  for (const GpsRecord& g : gps_) {
    a = std::min(a, g.keyframe);
    if (g.keyframe > m) {
      m = g.keyframe;
      last = &g;
    }
  }
  if (m <= a + 1 || keyframes_[m].stamp_s <= keyframes_[a].stamp_s) return 0.0;
  const double t_a = keyframes_[a].stamp_s;
  std::vector<Eigen::Vector3d> steps;  // steps[k - a - 1]: from keyframe k - 1 to k
  for (int k = a + 1; k < Size(); ++k) {
    steps.push_back(WheelStep(keyframes_[k - 1], links_[k - 1].displacement, links_[k - 1].stationary) *
                    (1.0 + odometry_scale_[0]));
  }
  const Eigen::Vector3d p_a = keyframes_[a].Pose().world_p_body;
  // The wheel step into keyframe k, turned by the ramp at the step's middle.
  const auto turned_step = [&](int k, double rate) -> Eigen::Vector3d {
    const double psi = rate * (0.5 * (keyframes_[k - 1].stamp_s + keyframes_[k].stamp_s) - t_a);
    return Eigen::AngleAxisd(psi, Eigen::Vector3d::UnitZ()) * steps[k - a - 1];
  };
  const auto driven = [&](int until, double rate) {
    Eigen::Vector3d p = p_a;
    for (int k = a + 1; k <= until; ++k) p += turned_step(k, rate);
    return p;
  };
  // Where the antenna's fix puts the keyframe's body origin (the lever turned with the body).
  const Eigen::Vector3d target = last->fix.world_p_antenna - keyframes_[m].Pose().world_q_body * last->lever;
  const double miss = (target - driven(m, 0.0)).head<2>().norm();
  if (miss < 1.0 || (target - p_a).head<2>().norm() < 1.0) return 0.0;
  // The bearing error as a function of the rate, solved by the secant method from the rate
  // that would turn a straight, uniformly driven chain onto the target (twice the end angle).
  const double span = keyframes_[m].stamp_s - t_a;
  const double wanted = Bearing(target - p_a);
  const auto error = [&](double rate) { return WrapAngle(Bearing(driven(m, rate) - p_a) - wanted); };
  double r0 = 0.0, e0 = error(r0);
  double r1 = -2.0 * e0 / span, e1 = error(r1);
  for (int it = 0; it < 30 && std::abs(e1) > 1e-6 && std::abs(e1 - e0) > 1e-15; ++it) {
    const double r2 = r1 - e1 * (r1 - r0) / (e1 - e0);
    r0 = r1;
    e0 = e1;
    r1 = r2;
    e1 = error(r1);
  }
  if (!std::isfinite(r1) || std::abs(e1) > 1e-3) return 0.0;
  if ((target - driven(m, r1)).head<2>().norm() >= miss) return 0.0;
  // Apply it: positions re-driven, orientations and velocities turned, after keyframe a.
  Eigen::Vector3d p = p_a;
  for (int k = a + 1; k < Size(); ++k) {
    p += turned_step(k, r1);
    Keyframe& out = keyframes_[k];
    const Eigen::AngleAxisd turn(r1 * (out.stamp_s - t_a), Eigen::Vector3d::UnitZ());
    Eigen::Map<Eigen::Vector3d>(out.pose.data()) = p;
    Eigen::Map<Eigen::Quaterniond> q(out.pose.data() + 3);
    q = (Eigen::Quaterniond(turn) * q).normalized();
    Eigen::Map<Eigen::Vector3d> v(out.speed_bias.data());
    v = turn * v;
  }
  return r1 * (keyframes_[Size() - 1].stamp_s - t_a);
}

int RobotGraph::KeyframeAtOrBefore(double stamp_s) const {
  const auto it = std::upper_bound(keyframes_.begin(), keyframes_.end(), stamp_s,
                                   [](double t, const Keyframe& k) { return t < k.stamp_s; });
  return it == keyframes_.begin() ? -1 : static_cast<int>(it - keyframes_.begin()) - 1;
}

bool RobotGraph::AddToProblem(ceres::Problem& problem, int first, ceres::Manifold* manifold,
                              bool constant_ranges, SolveReport* report, bool full) {
  // A keyframe that nothing measured (no IMU samples, no wheel travel, no standstill) is free:
  // the problem is degenerate. Report it and leave the estimate as it is.
  for (int k = first; k + 1 < Size(); ++k) {
    const Link& link = links_[k];
    if (link.pre->DeltaTime() <= 0.0 && link.travel_m <= 0.0 && !link.stationary) {
      report->usable = false;
      report->degenerate = true;
      report->message = "keyframe " + std::to_string(k + 1) + " is not constrained by any measurement";
      return false;
    }
  }
  const int n = Size();
  for (int k = first; k < n; ++k) {
    problem.AddParameterBlock(keyframes_[k].pose.data(), kPoseSize, manifold);
    problem.AddParameterBlock(keyframes_[k].speed_bias.data(), kSpeedBiasSize);
  }
  const bool by_process = BiasByProcess(full, first);
  if (by_process && !turn_on_bias_estimated_) {
    // Never smoothed yet: the turn-on constant starts where the window's biases are on average
    // (the in-run part averages out over a mission of many correlation times).
    Eigen::Matrix<double, 6, 1> mean = Eigen::Matrix<double, 6, 1>::Zero();
    for (const Keyframe& k : keyframes_)
      mean += Eigen::Map<const Eigen::Matrix<double, 6, 1>>(k.speed_bias.data() + 3);
    Eigen::Map<Eigen::Matrix<double, 6, 1>>(turn_on_bias_.data()) = mean / std::max(1, Size());
  }
  if (first == 0) {
    AddStartPrior(problem, keyframes_[0], by_process);
  } else if (marginal_.keyframe == first) {
    AddMarginalPrior(problem, keyframes_[first]);
  } else {
    // No marginal available (its covariance was singular): hold the oldest keyframe fixed.
    ++marginal_fallbacks_;
    problem.SetParameterBlockConstant(keyframes_[first].pose.data());
    problem.SetParameterBlockConstant(keyframes_[first].speed_bias.data());
  }
  for (int k = first; k + 1 < n; ++k)
    AddLink(problem, links_[k], keyframes_[k], keyframes_[k + 1], by_process);
  // The prior on the window's oldest keyframe holds what is older; its own measurements are
  // counted here (and go into the next prior when it leaves the window).
  for (int k = first; k < n; ++k) {
    AddUnaryFactors(problem, k, keyframes_[k], manifold, constant_ranges, first);
  }
  return true;
}

namespace {

// A whole mission's smoothing, run to convergence (GraphSettings' full_* fields).
SolveLimits FullSmoothingLimits(const GraphSettings& s) {
  SolveLimits limits;
  limits.max_iterations = s.max_iterations_full;
  limits.function_tolerance = s.full_function_tolerance;
  limits.parameter_tolerance = s.full_parameter_tolerance;
  limits.converged_step_m = s.full_converged_step_m;
  limits.threads = s.full_threads;
  limits.block_cholesky = s.full_block_cholesky;
  return limits;
}

}  // namespace

SolveReport RobotGraph::Solve(int first, int max_iterations, bool full, bool with_covariance,
                              const std::function<bool()>& abandon) {
  const SolveStart start = SolveStart::Now();
  ceres::Problem::Options problem_options;
  problem_options.manifold_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  ceres::Problem problem(problem_options);
  std::unique_ptr<ceres::Manifold> manifold(NewPoseManifold());
  SolveReport report;
  const auto turn_on = turn_on_bias_;
  if (!AddToProblem(problem, first, manifold.get(), true, &report, full)) return report;
  HoldOrEstimateOdometryScale(problem, full && first == 0 && estimate_scale_);
  SolveLimits limits = full ? FullSmoothingLimits(settings_) : SolveLimits{};
  limits.max_iterations = max_iterations;
  limits.abandon = abandon;
  const auto lines = StraightLines();
  SolveReport solved = SolveChecked(problem, {{&keyframes_, first}}, limits, start);
  if (!solved.usable) {
    RestoreStraightLines(lines);
    turn_on_bias_ = turn_on;
  } else if (BiasByProcess(full, first)) {
    turn_on_bias_estimated_ = true;
  }
  Eigen::Matrix<double, 6, 6> cov;
  if (with_covariance && solved.usable && PoseCovariance(problem, keyframes_.back().pose.data(), &cov)) {
    solved.newest_position_covariance = cov.topLeftCorner<3, 3>();  // the tangent is [dp, dq]
  }
  return solved;
}

SolveReport RobotGraph::SolveJointly(RobotGraph& leader, RobotGraph& follower) {
  const SolveStart start = SolveStart::Now();
  ceres::Problem::Options problem_options;
  problem_options.manifold_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  ceres::Problem problem(problem_options);
  std::unique_ptr<ceres::Manifold> manifold(NewPoseManifold());
  SolveReport report;
  const auto leader_turn_on = leader.turn_on_bias_, follower_turn_on = follower.turn_on_bias_;
  if (!leader.AddToProblem(problem, 0, manifold.get(), false, &report, true)) return report;
  if (!follower.AddToProblem(problem, 0, manifold.get(), false, &report, true)) return report;
  const double sigma = leader.settings_.range_sigma_m;
  for (RobotGraph* mover : {&leader, &follower}) {
    RobotGraph& reference = mover == &leader ? follower : leader;
    for (const RangeRecord& r : mover->ranges_) {
      const int ref = reference.KeyframeAtOrBefore(r.obs.reference_stamp_s);
      if (ref < 0) continue;
      double* self = mover->keyframes_[r.keyframe].pose.data();
      double* other = reference.keyframes_[ref].pose.data();
      r.AddTo(problem, self, other, sigma, leader.settings_.range_loss_scale);
    }
  }
  leader.HoldOrEstimateOdometryScale(problem, true);
  follower.HoldOrEstimateOdometryScale(problem, true);
  // The Follower on the lines of the straights the Leader saw, both free.
  for (RobotGraph* g : {&leader, &follower}) {
    RobotGraph& other = g == &leader ? follower : leader;
    for (const LineRecord& l : g->lines_) {
      if (l.anchor < 0 || l.anchor >= other.Size()) continue;
      if (l.straight < 0 || l.straight >= static_cast<int>(other.straights_.size())) continue;
      double* line = other.AddStraightBlock(problem, l.straight);
      problem.AddResidualBlock(PipeLineFactor::Create(l.frame, l.sigma_across, l.sigma_up), nullptr,
                               line, other.keyframes_[l.anchor].pose.data(),
                               g->keyframes_[l.keyframe].pose.data());
    }
  }
  const SolveLimits limits = FullSmoothingLimits(leader.settings_);
  const auto leader_lines = leader.StraightLines(), follower_lines = follower.StraightLines();
  SolveReport solved = SolveChecked(problem, {{&leader.keyframes_, 0}, {&follower.keyframes_, 0}}, limits, start);
  if (!solved.usable) {
    leader.RestoreStraightLines(leader_lines);
    follower.RestoreStraightLines(follower_lines);
    leader.turn_on_bias_ = leader_turn_on;
    follower.turn_on_bias_ = follower_turn_on;
  } else {
    for (RobotGraph* g : {&leader, &follower})
      g->turn_on_bias_estimated_ = g->BiasByProcess(true, 0);
  }
  return solved;
}

double* RobotGraph::AddStraightBlock(ceres::Problem& problem, int straight) {
  double* line = straights_[straight].line.data();
  if (problem.HasParameterBlock(line)) return line;
  if (settings_.wall_offset) {
    problem.AddParameterBlock(line, kStraightSize);
  } else {
    // Only the direction (l2, l3) is observed: the position across the axis is held.
    static ceres::SubsetManifold direction_only(kStraightSize, {0, 1});
    problem.AddParameterBlock(line, kStraightSize, &direction_only);
  }
  return line;
}

std::vector<std::array<double, 4>> RobotGraph::StraightLines() const {
  std::vector<std::array<double, 4>> out;
  out.reserve(straights_.size());
  for (const StraightRecord& s : straights_) out.push_back(s.line);
  return out;
}

void RobotGraph::RestoreStraightLines(const std::vector<std::array<double, 4>>& lines) {
  for (std::size_t i = 0; i < lines.size() && i < straights_.size(); ++i) straights_[i].line = lines[i];
}

void RobotGraph::RangeRecord::AddTo(ceres::Problem& problem, double* self, double* other,
                                    double sigma_m, double loss_scale) const {
  problem.AddResidualBlock(RangeFactor::Create(obs.range_m, target, pivot, sigma_m, centre),
                           new ceres::CauchyLoss(loss_scale), obs.this_is_leader ? self : other,
                           obs.this_is_leader ? other : self);
}

}  // namespace pipeslam
