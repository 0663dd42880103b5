// The environment registry: one table, environments made from a string.
//
//   MakeEnvironment("four_room")
//   MakeEnvironment("random_mdp(states=20,actions=3,features=2,seed=7)")
//
// Unknown names or parameters return an error that lists what exists.
// Spec().name is the normalized spec: the name, then the parameters that
// differ from their defaults in table order ("random_mdp(states=5,seed=7)").
#ifndef DSF_ENVS_REGISTRY_H_
#define DSF_ENVS_REGISTRY_H_

#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "dsf/core/status.h"
#include "dsf/envs/environment.h"

namespace dsf {

struct EnvInfo {
  std::string name;        // registry name, e.g. "random_mdp"
  std::string help;        // one line: what it is, its source
  std::string parameters;  // "states=20, actions=3, ..." with defaults
};

StatusOr<std::unique_ptr<Environment>> MakeEnvironment(std::string_view spec);

// Every registered environment, in table order.
std::vector<EnvInfo> ListEnvironments();

}  // namespace dsf

#endif  // DSF_ENVS_REGISTRY_H_
