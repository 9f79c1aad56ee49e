#include "world/network_validation.h"

#include <cmath>
#include <set>

#include "geometry/junction_cut.h"

namespace pipeslam {
namespace {

int ExpectedDegree(NodeType type) {
  switch (type) {
    case NodeType::kOpening: return 1;
    case NodeType::kBend: return 2;
    case NodeType::kTee: return 3;
    case NodeType::kFourWay: return 4;
  }
  return 0;
}

constexpr double kMaxSlope = 0.3;                // wheeled robots of this size, ~17 deg
constexpr double kMinBranchAngle = 30.0 * M_PI / 180.0;

}  // namespace

NodeBranches BranchesAt(const PipeNetwork& network, int node) {
  NodeBranches b;
  auto add = [&](int i) {
    const auto& p = network.pipes[i];
    if (p.from != node && p.to != node) return;
    const int other = p.from == node ? p.to : p.from;
    b.pipes.push_back(i);
    b.neighbours.push_back(other);
    b.directions.push_back(
        (network.nodes[other].world_p - network.nodes[node].world_p).normalized());
  };
  const bool indexed = network.pipes_at.size() == network.nodes.size() &&
                       network.indexed_pipes == network.pipes.size();
  if (indexed) {
    for (int i : network.pipes_at[node]) add(i);
  } else {
    for (int i = 0; i < static_cast<int>(network.pipes.size()); ++i) add(i);
  }
  return b;
}

double DeflectionAngle(const PipeNetwork& network, int node) {
  const NodeBranches b = BranchesAt(network, node);
  if (b.directions.size() != 2) return 0.0;
  // Incoming direction is -d0, outgoing d1.
  const double c = std::clamp(-b.directions[0].dot(b.directions[1]), -1.0, 1.0);
  return std::acos(c);
}

double FittingTrim(const PipeNetwork& network, int node, int pipe) {
  const NetworkNode& n = network.nodes[node];
  if (n.type == NodeType::kOpening) return 0.0;
  if (n.type == NodeType::kBend) {
    return n.bend_radius_m * std::tan(0.5 * DeflectionAngle(network, node));
  }
  const NodeBranches b = BranchesAt(network, node);
  const double radius = 0.5 * network.pipes[pipe].inner_diameter_m;
  for (std::size_t i = 0; i < b.pipes.size(); ++i) {
    if (b.pipes[i] == pipe) {
      return JunctionRingDistance(SnapThroughBranches(b.directions), static_cast<int>(i), radius);
    }
  }
  return 0.0;
}

std::vector<NetworkProblem> ValidateNetwork(const PipeNetwork& network,
                                            const std::vector<Route>& routes) {
  std::vector<NetworkProblem> problems;
  auto add = [&](int line, const std::string& m) { problems.push_back({line, m}); };

  std::set<std::pair<int, int>> seen;
  for (const auto& p : network.pipes) {
    const auto key = std::minmax(p.from, p.to);
    if (!seen.insert(key).second) {
      add(p.source_line, "duplicate pipe between '" + network.nodes[p.from].id + "' and '" +
                             network.nodes[p.to].id + "'");
    }
    const Eigen::Vector3d d = network.nodes[p.to].world_p - network.nodes[p.from].world_p;
    const double run = d.head<2>().norm();
    if (d.norm() < p.inner_diameter_m) {
      add(p.source_line, "pipe is shorter than its diameter");
    } else if (run < 1e-9 || std::abs(d.z()) / run > kMaxSlope) {
      add(p.source_line, "pipe slope " + std::to_string(std::abs(d.z()) / std::max(run, 1e-9)) +
                             " exceeds " + std::to_string(kMaxSlope) + " (robots cannot climb it)");
    }
  }
  if (!problems.empty()) return problems;

  for (int i = 0; i < static_cast<int>(network.nodes.size()); ++i) {
    const NetworkNode& n = network.nodes[i];
    const NodeBranches b = BranchesAt(network, i);
    const int degree = static_cast<int>(b.pipes.size());
    if (degree != ExpectedDegree(n.type)) {
      add(n.source_line, std::string(NodeTypeName(n.type)) + " '" + n.id + "' has " +
                             std::to_string(degree) + " pipes, expected " +
                             std::to_string(ExpectedDegree(n.type)));
      continue;
    }
    if (n.type == NodeType::kBend) {
      const double phi = DeflectionAngle(network, i);
      if (phi < 1.0 * M_PI / 180.0) {
        add(n.source_line, "bend '" + n.id + "' does not turn (deflection below 1 deg)");
      } else if (phi > 150.0 * M_PI / 180.0) {
        add(n.source_line, "bend '" + n.id + "' turns more than 150 deg");
      }
      const double r0 = 0.5 * network.pipes[b.pipes[0]].inner_diameter_m;
      const double r1 = 0.5 * network.pipes[b.pipes[1]].inner_diameter_m;
      if (std::abs(r0 - r1) > 1e-9) add(n.source_line, "bend '" + n.id + "' joins pipes of different diameters");
      if (n.bend_radius_m < 1.01 * r0) {
        add(n.source_line, "bend '" + n.id + "' radius must exceed the pipe radius");
      }
    }
    if (n.type == NodeType::kTee || n.type == NodeType::kFourWay) {
      const double r0 = 0.5 * network.pipes[b.pipes[0]].inner_diameter_m;
      for (int p : b.pipes) {
        if (std::abs(0.5 * network.pipes[p].inner_diameter_m - r0) > 1e-9) {
          add(n.source_line, "junction '" + n.id + "' joins pipes of different diameters");
        }
      }
      for (int a = 0; a < degree; ++a) {
        for (int c = a + 1; c < degree; ++c) {
          if (std::acos(std::clamp(b.directions[a].dot(b.directions[c]), -1.0, 1.0)) <
              kMinBranchAngle) {
            add(n.source_line, "junction '" + n.id + "' has branches closer than 30 deg");
          }
        }
      }
      if (!BranchesSurroundNode(SnapThroughBranches(b.directions))) {
        add(n.source_line, "junction '" + n.id +
                               "' has all branches on one side (no branch can continue the "
                               "others); use a bend and a junction instead");
      }
    }
  }
  if (!problems.empty()) return problems;

  for (int i = 0; i < static_cast<int>(network.pipes.size()); ++i) {
    const auto& p = network.pipes[i];
    const double length = (network.nodes[p.to].world_p - network.nodes[p.from].world_p).norm();
    const double trims = FittingTrim(network, p.from, i) + FittingTrim(network, p.to, i);
    if (trims > length - 0.05) {
      add(p.source_line, "pipe '" + network.nodes[p.from].id + "'-'" + network.nodes[p.to].id +
                             "' is too short for its fittings (" + std::to_string(length) +
                             " m, fittings need " + std::to_string(trims) + " m)");
    }
  }

  auto connected = [&](int a, int c) { return seen.count(std::minmax(a, c)) > 0; };
  for (const auto& r : routes) {
    const int first = r.via_nodes.front();
    const int last = r.via_nodes.back();
    if (network.nodes[first].type != NodeType::kOpening ||
        network.nodes[last].type != NodeType::kOpening) {
      add(r.source_line, "route '" + r.name + "' must start and end at openings");
    }
    for (std::size_t k = 1; k < r.via_nodes.size(); ++k) {
      if (!connected(r.via_nodes[k - 1], r.via_nodes[k])) {
        add(r.source_line, "route '" + r.name + "': no pipe between '" + network.nodes[r.via_nodes[k - 1]].id +
                   "' and '" + network.nodes[r.via_nodes[k]].id + "'");
      }
      if (k + 1 < r.via_nodes.size() && r.via_nodes[k - 1] == r.via_nodes[k + 1]) {
        add(r.source_line, "route '" + r.name + "' turns back at '" + network.nodes[r.via_nodes[k]].id + "'");
      }
    }
  }
  return problems;
}

}  // namespace pipeslam
