// Runs body(0), ..., body(threads - 1) at once, body(0) on the calling thread, and waits for
// all of them. Each body takes its share of the work by its index (i = t, t + threads, ...).
#pragma once

#include <algorithm>
#include <thread>
#include <vector>

namespace pipeslam {

template <typename Body>
void ParallelFor(unsigned threads, const Body& body) {
  threads = std::max(1u, threads);
  std::vector<std::thread> workers;
  for (unsigned t = 1; t < threads; ++t) workers.emplace_back(body, t);
  body(0u);
  for (auto& w : workers) w.join();
}

}  // namespace pipeslam
