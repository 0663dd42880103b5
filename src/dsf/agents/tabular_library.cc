#include "dsf/agents/tabular_library.h"

#include <algorithm>

namespace dsf {

void TabularLibraryState::Use(
    std::span<Policy* const> library,
    const std::function<bool(const Policy&, int)>& differs) {
  changed_.assign(library.size(), 0);
  for (const Policy* member : library) {
    if (std::find(known_.begin(), known_.end(), member) != known_.end()) {
      continue;
    }
    known_.push_back(member);
    if (member == handed_over_) continue;  // its every write was visited
    const int n = static_cast<int>(visited_.size());
    for (int s = 0; s < n; ++s) {
      if (!visited_[s] && differs(*member, s)) visited_[s] = 1;
    }
  }
}

std::vector<int> TabularLibraryState::Changed() const {
  std::vector<int> out;
  for (size_t i = 0; i < changed_.size(); ++i) {
    if (changed_[i]) out.push_back(static_cast<int>(i));
  }
  return out;
}

}  // namespace dsf
