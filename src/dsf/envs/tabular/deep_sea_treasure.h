// DeepSeaTreasure, convex map (Yang et al. 2019; docs/design.md §4.1).
//
// An 11×11 grid, rows downward from the start at (0, 0). Ten treasures sit
// on a staircase; the cells below each treasure are sea floor (impassable),
// column 10 is open water down to the last row. Actions: 0 up, 1 down,
// 2 left, 3 right; a move into sea floor or off the grid stays put.
// φ = [treasure value on arrival, −1 every step (the arrival step too)];
// arriving on a treasure terminates. 100-step limit, γ = 0.99.
//
// States are the passable cells (water and treasures) in row-major order, so
// the start is state 0. Treasure cells are absorbing terminal states: a
// terminal outcome's next state is the treasure reached, so the final
// observation shows where the submarine ended. Observation: (row, col), or
// scaled, or the one-hot of the state (DeepSeaTreasureObservation).
#ifndef DSF_ENVS_TABULAR_DEEP_SEA_TREASURE_H_
#define DSF_ENVS_TABULAR_DEEP_SEA_TREASURE_H_

#include <array>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "dsf/envs/environment.h"
#include "dsf/envs/tabular/tabular_model.h"

namespace dsf {

struct DeepSeaTreasureCell {
  int row;
  int col;
  double value;  // φ_0 on arrival
};

// The ten treasures of the convex map, nearest first (docs/design.md §4.1).
inline constexpr std::array<DeepSeaTreasureCell, 10> kDeepSeaTreasures = {{
    {1, 0, 0.7},
    {2, 1, 8.2},
    {3, 2, 11.5},
    {4, 3, 14.0},
    {4, 4, 15.1},
    {4, 5, 16.1},
    {7, 6, 19.6},
    {7, 7, 20.3},
    {9, 8, 22.4},
    {10, 9, 23.7},
}};

inline constexpr int kDeepSeaTreasureSize = 11;
inline constexpr int kDeepSeaTreasureMaxSteps = 100;
inline constexpr double kDeepSeaTreasureGamma = 0.99;

enum DeepSeaTreasureAction {
  kDstUp = 0,
  kDstDown = 1,
  kDstLeft = 2,
  kDstRight = 3
};

// The state index of cell (row, col), or -1 for sea floor or off the grid.
int DeepSeaTreasureState(int row, int col);

// The Pareto front of discounted vector returns from the start, one point
// per treasure, nearest first: treasure i reached by a shortest path of
// n_i = row + col steps gives [value·γ^(n_i − 1), −(1 − γ^n_i)/(1 − γ)]
// (1 − γ^n over 1 − γ is n at γ = 1). On the convex map every point is
// optimal for some w (tested against value iteration).
std::vector<std::array<double, 2>> DeepSeaTreasureFront(double gamma);

// How many front points some vector of `vectors` matches within `rel_tol`
// relative to the point in both components.
int DeepSeaTreasureFrontPointsWithin(
    std::span<const std::vector<double>> vectors, double gamma,
    double rel_tol);

// The exact model (72 states, 4 actions, 2 features, start state 0).
std::shared_ptr<const TabularModel> MakeDeepSeaTreasureModel();

// How a state is shown to a learner that reads observations (the deep ones).
struct DeepSeaTreasureObservation {
  // false: the cell's (row, col) times `scale` (obs_dim 2); true: the
  // one-hot of the state index (obs_dim 72, a tabular learner's view as
  // floats)
  bool one_hot = false;
  double scale = 1.0;  // coordinates only; 0.1 maps the grid onto [0, 1]
};

// The environment; `name` becomes Spec().name.
std::unique_ptr<Environment> MakeDeepSeaTreasure(
    std::string name = "deep_sea_treasure",
    DeepSeaTreasureObservation observation = {});

}  // namespace dsf

#endif  // DSF_ENVS_TABULAR_DEEP_SEA_TREASURE_H_
