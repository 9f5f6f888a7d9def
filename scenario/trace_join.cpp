#include "scenario/trace_join.hpp"

#include <algorithm>

namespace tcss::scenario {

std::vector<std::ptrdiff_t> join_ticks(const std::vector<std::int64_t>& sample_ns,
                                       const std::vector<std::int64_t>& due_ns,
                                       std::int64_t max_age_ns) {
  std::vector<std::ptrdiff_t> match(sample_ns.size(), -1);
  for (std::size_t i = 0; i < sample_ns.size(); ++i) {
    const std::int64_t t = sample_ns[i];
    // The first tick due after t; the one before it is the latest at or before t.
    const auto after = std::upper_bound(due_ns.begin(), due_ns.end(), t);
    if (after == due_ns.begin()) continue;
    const auto at = after - 1;
    if (t - *at > max_age_ns) continue;
    match[i] = at - due_ns.begin();
  }
  return match;
}

}  // namespace tcss::scenario
