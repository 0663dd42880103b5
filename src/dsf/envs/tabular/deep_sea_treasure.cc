#include "dsf/envs/tabular/deep_sea_treasure.h"

#include <algorithm>
#include <cmath>
#include <utility>
#include <vector>

#include "dsf/core/check.h"
#include "dsf/envs/tabular/tabular_env.h"

namespace dsf {
namespace {

constexpr int kSize = kDeepSeaTreasureSize;
constexpr int kNumActions = 4;
constexpr int kNumFeatures = 2;
// row and column change of up, down, left, right
constexpr int kDRow[kNumActions] = {-1, 1, 0, 0};
constexpr int kDCol[kNumActions] = {0, 0, -1, 1};

// The deepest passable row of a column: its treasure's row, or the last row
// for the open-water column.
int DeepestRow(int col) {
  for (const DeepSeaTreasureCell& t : kDeepSeaTreasures) {
    if (t.col == col) return t.row;
  }
  return kSize - 1;
}

// The treasure at (row, col), or nullptr.
const DeepSeaTreasureCell* TreasureAt(int row, int col) {
  for (const DeepSeaTreasureCell& t : kDeepSeaTreasures) {
    if (t.row == row && t.col == col) return &t;
  }
  return nullptr;
}

struct Cells {
  std::vector<int> index;  // [kSize*kSize] state of each cell, -1 sea floor
  std::vector<int> row;    // [S]
  std::vector<int> col;    // [S]
};

Cells EnumerateCells() {
  Cells cells;
  cells.index.assign(kSize * kSize, -1);
  for (int r = 0; r < kSize; ++r) {
    for (int c = 0; c < kSize; ++c) {
      if (r > DeepestRow(c)) continue;
      cells.index[r * kSize + c] = static_cast<int>(cells.row.size());
      cells.row.push_back(r);
      cells.col.push_back(c);
    }
  }
  return cells;
}

}  // namespace

int DeepSeaTreasureState(int row, int col) {
  if (row < 0 || row >= kSize || col < 0 || col >= kSize) return -1;
  return EnumerateCells().index[row * kSize + col];
}

std::vector<std::array<double, 2>> DeepSeaTreasureFront(double gamma) {
  std::vector<std::array<double, 2>> front;
  for (const DeepSeaTreasureCell& t : kDeepSeaTreasures) {
    const int n = t.row + t.col;
    const double time =
        gamma == 1.0 ? -n : -(1.0 - std::pow(gamma, n)) / (1.0 - gamma);
    front.push_back({t.value * std::pow(gamma, n - 1), time});
  }
  return front;
}

int DeepSeaTreasureFrontPointsWithin(
    std::span<const std::vector<double>> vectors, double gamma,
    double rel_tol) {
  int found = 0;
  for (const std::array<double, 2>& point : DeepSeaTreasureFront(gamma)) {
    bool hit = false;
    for (const std::vector<double>& v : vectors) {
      if (v.size() != 2) continue;
      hit = hit || (std::abs(v[0] - point[0]) <= rel_tol * std::abs(point[0]) &&
                    std::abs(v[1] - point[1]) <= rel_tol * std::abs(point[1]));
    }
    found += hit;
  }
  return found;
}

std::shared_ptr<const TabularModel> MakeDeepSeaTreasureModel() {
  const Cells cells = EnumerateCells();
  auto model = std::make_shared<TabularModel>();
  const int num_states = static_cast<int>(cells.row.size());
  model->num_states = num_states;
  model->num_actions = kNumActions;
  model->feature_dim = kNumFeatures;
  model->initial.assign(num_states, 0.0);
  model->initial[cells.index[0]] = 1.0;

  // one deterministic outcome per (s, a)
  for (int s = 0; s < num_states; ++s) {
    const int r = cells.row[s];
    const int c = cells.col[s];
    const bool on_treasure = TreasureAt(r, c) != nullptr;
    for (int a = 0; a < kNumActions; ++a) {
      model->begin.push_back(model->NumOutcomes());
      model->prob.push_back(1.0);
      if (on_treasure) {
        // an absorbing terminal cell: never stepped from in an episode
        model->next.push_back(s);
        model->terminal.push_back(1);
        model->phi.insert(model->phi.end(), {0.0, 0.0});
        continue;
      }
      // sea floor or the grid's edge: stay put
      int nr = r + kDRow[a];
      int nc = c + kDCol[a];
      int target = (nr >= 0 && nr < kSize && nc >= 0 && nc < kSize)
                       ? cells.index[nr * kSize + nc]
                       : -1;
      if (target < 0) {
        target = s;
        nr = r;
        nc = c;
      }
      const DeepSeaTreasureCell* treasure = TreasureAt(nr, nc);
      model->next.push_back(target);
      model->terminal.push_back(treasure != nullptr ? 1 : 0);
      model->phi.insert(model->phi.end(),
                        {treasure != nullptr ? treasure->value : 0.0, -1.0});
    }
  }
  model->begin.push_back(model->NumOutcomes());
  const Status valid = model->Validate();
  DSF_CHECK_MSG(valid.ok(), valid.message());
  return model;
}

std::unique_ptr<Environment> MakeDeepSeaTreasure(
    std::string name, DeepSeaTreasureObservation observation) {
  auto cells = std::make_shared<const Cells>(EnumerateCells());
  std::shared_ptr<const TabularModel> model = MakeDeepSeaTreasureModel();
  EnvSpec spec;
  spec.name = std::move(name);
  spec.obs_dim = observation.one_hot ? model->num_states : 2;
  spec.num_actions = kNumActions;
  spec.feature_dim = kNumFeatures;
  spec.num_states = model->num_states;
  spec.max_steps = kDeepSeaTreasureMaxSteps;
  spec.gamma = kDeepSeaTreasureGamma;
  StateEncoder encoder;
  if (observation.one_hot) {
    encoder = OneHotEncoder();
  } else {
    const float scale = static_cast<float>(observation.scale);
    encoder = [cells, scale](int state, std::span<float> x) {
      x[0] = scale * static_cast<float>(cells->row[state]);
      x[1] = scale * static_cast<float>(cells->col[state]);
    };
  }
  return std::make_unique<TabularEnv>(std::move(model), std::move(spec),
                                      std::move(encoder));
}

}  // namespace dsf
