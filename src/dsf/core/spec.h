// Parsing of component specs written as "name" or "name(args)", the one
// syntax every registry uses: "four_room", "cvar(0.25)",
// "random_mdp(states=20,actions=3,features=2,seed=7)".
#ifndef DSF_CORE_SPEC_H_
#define DSF_CORE_SPEC_H_

#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "dsf/core/status.h"

namespace dsf {

struct ParsedSpec {
  std::string name;
  // In order of appearance; key is empty for a positional argument.
  std::vector<std::pair<std::string, std::string>> args;
};

// Splits "name(a, k=v, ...)" into its name and arguments, trimming blanks.
// Errors on an empty name, unbalanced parentheses, an empty argument or
// text after the closing parenthesis.
StatusOr<ParsedSpec> ParseSpec(std::string_view text);

// Typed readers for one argument value; the error names the key.
StatusOr<double> SpecDouble(std::string_view key, std::string_view value);
StatusOr<int> SpecInt(std::string_view key, std::string_view value);

}  // namespace dsf

#endif  // DSF_CORE_SPEC_H_
