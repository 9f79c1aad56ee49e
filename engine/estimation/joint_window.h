// The cooperative online estimate as one sliding window over both robots' graphs.
//
// A range ties the mover's keyframe to the keyframe the reference robot stands on. Solving
// each robot's window alone, that reference is a constant: the range then reads as an
// absolute fix, and each creep cycle hands the mover an uncertainty it does not have (the
// reference's own error is forgotten). Here both keyframes are states of one problem. The
// window holds the mover's newest `mover_keyframes` keyframes and the standing robot's newest
// `standing_keyframes`. A keyframe leaving it is marginalised with every factor that touches
// it (its link to the next keyframe, its GPS, attitude and wall factors, the ranges and pipe
// lines to the other robot, the prior so far): the Schur complement is a prior
// (factors/joint_prior_factor.h) on whatever those factors touched, so the two robots'
// correlation is carried, not dropped. The wheels' scale errors are states too: the window
// estimates them, and the prior keeps what every past link said about them. So are the
// straights' lines (the wall factor's landmarks): a line stays a state, in the prior once its
// first sweeps have left, until it is retired (the Leader has left that straight) and no
// factor in the window uses it; then it is marginalised out of the prior. Held constant
// instead, a line would hand every later sweep an exact heading.
//
// Not modelled: first-estimate Jacobians (the prior is linearised where each state was when a
// factor on it left).
#pragma once

#include <memory>
#include <vector>

#include "estimation/robot_graph.h"

namespace pipeslam {

struct PriorState;

class JointWindow {
 public:
  // graphs: the robots' graphs, alive as long as this; graph 0 owns the pan pivot (the Leader).
  JointWindow(std::vector<RobotGraph*> graphs, int mover_keyframes, int standing_keyframes);
  ~JointWindow();

  // After graph `mover` added a keyframe (and its factors): marginalises what left the window,
  // solves the window, and with_covariance also gives the newest keyframe's position
  // covariance (for the NEES).
  SolveReport Solve(int mover, bool with_covariance = false);

  // The Leader has left this straight of graph's: no new factor will use its line.
  void RetireStraight(int graph, int straight);

  int FirstActive(int graph) const { return first_[graph]; }
  // Tangent dimension of the prior (15 per keyframe in it, 1 per scale).
  int PriorDimension() const;
  int PriorKeyframes() const;
  int PriorLines() const;
  long MarginalisationFallbacks() const { return fallbacks_; }
  long CrossFactorsDropped() const { return dropped_; }
  // The window's covariance of graph's keyframe k (active) at the current estimate, tangent
  // [p, full-angle rotation (left)], from the window problem with its prior.
  bool KeyframeCovariance(int graph, int keyframe, Eigen::Matrix<double, 6, 6>* covariance);

 private:
  enum class Kind { kKeyframe, kScale, kLine };
  struct StateRef {
    Kind kind = Kind::kKeyframe;
    int graph = 0;
    int index = 0;  // the keyframe, or the straight
    bool operator==(const StateRef& o) const {
      return kind == o.kind && graph == o.graph && index == o.index;
    }
  };
  // A factor between the two robots: a range (owner: the keyframe it was measured at) or a
  // pipe line (owner: the Follower's keyframe, partner: the Leader's anchor keyframe).
  struct Cross {
    int owner = 0, owner_keyframe = 0;
    int partner = 0, partner_keyframe = -1;  // -1: no keyframe of the partner (held constant)
    bool is_line = false;
    int record = 0;
    bool consumed = false;
  };
  void Index();
  bool Active(int graph, int keyframe) const;
  bool LineGone(int graph, int straight) const;
  bool LineInUse(int graph, int straight) const;  // by a factor of the window
  // The graph's `count` oldest active keyframes leave, in one Schur complement.
  void Marginalise(int graph, int count);
  void MarginaliseRetiredLines();
  // The prior becomes the Schur complement of the problem's factors onto `kept`, eliminating
  // `eliminated`, linearised at the current estimate. False when the evaluation failed.
  bool Eliminate(ceres::Problem& problem, const std::vector<StateRef>& eliminated,
                 const std::vector<StateRef>& kept);
  void AddState(ceres::Problem& problem, ceres::Manifold* manifold, const StateRef& s);
  double* LineBlock(ceres::Problem& problem, int graph, int straight);
  bool BuildWindow(ceres::Problem& problem, ceres::Manifold* manifold, SolveReport* report);
  void AddPrior(ceres::Problem& problem, ceres::Manifold* manifold);
  void AddCross(ceres::Problem& problem, ceres::Manifold* manifold, const Cross& c);
  void AddStatePriors(ceres::Problem& problem, int graph, bool with_scale);
  std::vector<double*> Blocks(const StateRef& s) const;

  std::vector<RobotGraph*> graphs_;
  int mover_keyframes_, standing_keyframes_;
  std::vector<int> first_;               // the oldest active keyframe per graph
  std::vector<bool> start_prior_left_;   // keyframe 0's surveyed prior not yet marginalised
  std::vector<bool> scale_prior_left_;   // the tyres' tolerance not yet in the prior
  std::vector<bool> held_;               // a marginalisation failed: the oldest keyframe held
  std::vector<StateRef> prior_refs_;
  std::vector<PriorState> prior_states_;
  Eigen::MatrixXd prior_sqrt_information_;
  Eigen::VectorXd prior_offset_;
  std::vector<Cross> crosses_;
  std::vector<std::pair<int, int>> retired_, gone_;  // lines (graph, straight)
  std::vector<std::size_t> ranges_indexed_, lines_indexed_;
  long fallbacks_ = 0;
  long dropped_ = 0;
};

}  // namespace pipeslam
