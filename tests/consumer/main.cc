// Uses an installed dsf as another project would: makes DeepSeaTreasure by
// name, steps it onto the nearest treasure, and solves it exactly for the
// treasure-only task. check_install.cmake compares the printed lines.
#include <iostream>
#include <memory>
#include <vector>

#include "dsf/core/rng.h"
#include "dsf/envs/environment.h"
#include "dsf/envs/registry.h"
#include "dsf/envs/tabular/oracles.h"

int main() {
  auto env = dsf::MakeEnvironment("deep_sea_treasure");
  if (!env.ok()) {
    std::cerr << "error: " << env.status().message() << "\n";
    return 1;
  }
  const dsf::EnvSpec& spec = (*env)->Spec();
  std::cout << "env " << spec.name << " states " << spec.num_states
            << " actions " << spec.num_actions << " features "
            << spec.feature_dim << "\n";

  // down from the start (0, 0) lands on the 0.7 treasure at (1, 0)
  dsf::Rng rng(1);
  dsf::TimeStep step;
  (*env)->Reset(rng, &step);
  (*env)->Step(/*action=*/1, &step);
  std::cout << "step down phi " << step.phi[0] << " " << step.phi[1]
            << " terminated " << step.terminated << "\n";

  // w = (1, 0): the optimal policy goes right, for the farthest treasure
  const std::vector<double> w = {1.0, 0.0};
  const dsf::OptimalSolution solution =
      dsf::SolveOptimal(*(*env)->Model(), w, spec.gamma);
  std::cout.precision(12);
  std::cout << "optimal action " << solution.policy[0] << " value "
            << solution.q[solution.policy[0]] << "\n";
  return 0;
}
