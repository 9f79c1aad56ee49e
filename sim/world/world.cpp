#include "world/world.h"

#include <stdexcept>

namespace pipeslam {

const char* NodeTypeName(NodeType type) {
  switch (type) {
    case NodeType::kOpening: return "opening";
    case NodeType::kBend: return "bend";
    case NodeType::kTee: return "tee";
    case NodeType::kFourWay: return "four-way";
  }
  return "unknown";
}

void PipeNetwork::IndexPipes() {
  pipes_at.assign(nodes.size(), {});
  for (int i = 0; i < static_cast<int>(pipes.size()); ++i) {
    const NetworkPipe& p = pipes[i];
    if (p.from >= 0 && p.from < static_cast<int>(nodes.size())) pipes_at[p.from].push_back(i);
    if (p.to != p.from && p.to >= 0 && p.to < static_cast<int>(nodes.size())) pipes_at[p.to].push_back(i);
  }
  indexed_pipes = pipes.size();
}

const Route& World::MissionRoute() const {
  if (routes.empty()) throw std::runtime_error(source_path + ": world has no route");
  if (mission.route.empty()) return routes.front();
  for (const auto& r : routes) {
    if (r.name == mission.route) return r;
  }
  throw std::runtime_error(source_path + ": mission route '" + mission.route + "' not defined");
}

}  // namespace pipeslam
