// The library bookkeeping both tabular learners share (docs/design.md
// §5.1): which members a task changed (update_library), and the states
// where some policy may differ from the learners' `init` (the warm start
// skips the others).
#ifndef DSF_AGENTS_TABULAR_LIBRARY_H_
#define DSF_AGENTS_TABULAR_LIBRARY_H_

#include <cstdint>
#include <functional>
#include <span>
#include <vector>

#include "dsf/agents/policy.h"

namespace dsf {

class TabularLibraryState {
 public:
  explicit TabularLibraryState(int num_states) : visited_(num_states, 0) {}

  // A task's library: no member changed yet. A member seen for the first
  // time that is not the policy this learner handed over last is read
  // once: `differs(member, s)` tells whether its rows at state s differ
  // from init, and such states count as visited.
  void Use(std::span<Policy* const> library,
           const std::function<bool(const Policy&, int)>& differs);
  // The policy FinishTask hands over: every write to it went through Visit.
  void HandedOver(const Policy* policy) { handed_over_ = policy; }

  void Visit(int s) { visited_[s] = 1; }
  bool visited(int s) const { return visited_[s] != 0; }
  void MarkChanged(int member) { changed_[member] = 1; }
  // The members changed since Use, in index order.
  std::vector<int> Changed() const;

 private:
  std::vector<uint8_t> visited_;          // [S]
  std::vector<char> changed_;             // [library size]
  std::vector<const Policy*> known_;      // accounted for in visited_
  const Policy* handed_over_ = nullptr;
};

}  // namespace dsf

#endif  // DSF_AGENTS_TABULAR_LIBRARY_H_
