#include "dsf/envs/tabular/four_room.h"

#include <mutex>
#include <utility>

#include "dsf/core/check.h"
#include "dsf/envs/tabular/tabular_env.h"

namespace dsf {
namespace {

constexpr int kSize = kFourRoomSize;
constexpr int kCells = kSize * kSize;
constexpr int kBits = kFourRoomShapes;
constexpr uint32_t kBitMask = (1u << kBits) - 1;
constexpr int kNumActions = 4;
constexpr int kD = kFourRoomFeatures;
// row and column change of left, up, right, down
constexpr int kDRow[kNumActions] = {0, -1, 0, 1};
constexpr int kDCol[kNumActions] = {-1, 0, 1, 0};

char MapAt(int row, int col) { return kFourRoomMap[row][col]; }

// Per cell: shape number or -1, found once in reading order.
struct CellTable {
  int shape[kCells];
  int type[kFourRoomShapes];
  int start = -1;
  int goal = -1;
};

const CellTable& Cells() {
  static const CellTable table = [] {
    CellTable t;
    int next_shape = 0;
    for (int r = 0; r < kSize; ++r) {
      DSF_CHECK_EQ(static_cast<int>(kFourRoomMap[r].size()), kSize);
      for (int c = 0; c < kSize; ++c) {
        const char ch = MapAt(r, c);
        const int cell = r * kSize + c;
        t.shape[cell] = -1;
        if (ch >= '1' && ch <= '3') {
          t.type[next_shape] = ch - '1';
          t.shape[cell] = next_shape++;
        } else if (ch == '_') {
          t.start = cell;
        } else if (ch == 'G') {
          t.goal = cell;
        }
      }
    }
    DSF_CHECK_EQ(next_shape, kFourRoomShapes);
    DSF_CHECK_GE(t.start, 0);
    DSF_CHECK_GE(t.goal, 0);
    return t;
  }();
  return table;
}

}  // namespace

int FourRoomShapeAt(int row, int col) {
  DSF_CHECK(row >= 0 && row < kSize && col >= 0 && col < kSize);
  return Cells().shape[row * kSize + col];
}

int FourRoomShapeType(int shape) {
  DSF_CHECK(shape >= 0 && shape < kFourRoomShapes);
  return Cells().type[shape];
}

std::shared_ptr<const FourRoomWorld> FourRoomWorld::Build() {
  const CellTable& cells = Cells();
  std::shared_ptr<FourRoomWorld> world(new FourRoomWorld());
  auto model = std::make_shared<TabularModel>();
  std::vector<uint32_t>& key = world->key_;
  std::vector<int32_t>& state_of_key = world->state_of_key_;
  state_of_key.assign(static_cast<size_t>(kCells) << kBits, -1);

  // upper bound on the states: every free cell with every bit pattern
  int free_cells = 0;
  for (int cell = 0; cell < kCells; ++cell) {
    free_cells += MapAt(cell / kSize, cell % kSize) != 'X';
  }
  const size_t max_states = static_cast<size_t>(free_cells) << kBits;
  key.reserve(max_states);
  model->next.reserve(max_states * kNumActions);
  model->terminal.reserve(max_states * kNumActions);
  model->phi.reserve(max_states * kNumActions * kD);

  // breadth-first search; key doubles as the queue, its order the indices
  const auto visit = [&](uint32_t k) {
    int32_t& s = state_of_key[k];
    if (s < 0) {
      s = static_cast<int32_t>(key.size());
      key.push_back(k);
    }
    return s;
  };
  visit(static_cast<uint32_t>(cells.start) << kBits);
  for (size_t i = 0; i < key.size(); ++i) {
    const int cell = static_cast<int>(key[i] >> kBits);
    const uint32_t bits = key[i] & kBitMask;
    const int r = cell / kSize;
    const int c = cell % kSize;
    for (int a = 0; a < kNumActions; ++a) {
      double phi[kD] = {0.0, 0.0, 0.0};
      uint8_t terminal = 0;
      uint32_t next_key = key[i];
      const int nr = r + kDRow[a];
      const int nc = c + kDCol[a];
      if (cell == cells.goal) {
        // absorbing terminal cell: never stepped from in an episode
        terminal = 1;
      } else if (nr >= 0 && nr < kSize && nc >= 0 && nc < kSize &&
                 MapAt(nr, nc) != 'X') {
        const int target = nr * kSize + nc;
        uint32_t next_bits = bits;
        const int shape = cells.shape[target];
        if (target == cells.goal) {
          phi[0] = phi[1] = phi[2] = 1.0;
          terminal = 1;
        } else if (shape >= 0 && !(bits >> shape & 1u)) {
          phi[cells.type[shape]] = 1.0;
          next_bits |= 1u << shape;
        }
        next_key = static_cast<uint32_t>(target) << kBits | next_bits;
      }
      model->next.push_back(visit(next_key));
      model->terminal.push_back(terminal);
      model->phi.insert(model->phi.end(), phi, phi + kD);
    }
  }

  // deterministic: one outcome per (s, a), probability 1
  const int num_states = static_cast<int>(key.size());
  const size_t outcomes = static_cast<size_t>(num_states) * kNumActions;
  model->num_states = num_states;
  model->num_actions = kNumActions;
  model->feature_dim = kD;
  model->initial.assign(num_states, 0.0);
  model->initial[0] = 1.0;
  model->begin.resize(outcomes + 1);
  for (size_t o = 0; o <= outcomes; ++o) model->begin[o] = static_cast<int>(o);
  model->prob.assign(outcomes, 1.0);
  world->model_ = std::move(model);
  return world;
}

std::shared_ptr<const FourRoomWorld> FourRoomWorld::Shared() {
  // a cache, not state: it holds only a weak reference to an immutable world
  static std::mutex mutex;
  static std::weak_ptr<const FourRoomWorld> cached;
  std::lock_guard<std::mutex> lock(mutex);
  std::shared_ptr<const FourRoomWorld> world = cached.lock();
  if (world == nullptr) {
    world = Build();
    cached = world;
  }
  return world;
}

int FourRoomWorld::StateIndex(int row, int col, uint32_t collected) const {
  if (row < 0 || row >= kSize || col < 0 || col >= kSize) return -1;
  if (collected > kBitMask) return -1;
  const uint32_t k =
      static_cast<uint32_t>(row * kSize + col) << kBits | collected;
  return state_of_key_[k];
}

int FourRoomWorld::Row(int state) const {
  return static_cast<int>(key_[state] >> kBits) / kSize;
}

int FourRoomWorld::Col(int state) const {
  return static_cast<int>(key_[state] >> kBits) % kSize;
}

uint32_t FourRoomWorld::Collected(int state) const {
  return key_[state] & kBitMask;
}

void FourRoomWorld::Encode(int state, std::span<float> x) const {
  const uint32_t k = key_[state];
  const int cell = static_cast<int>(k >> kBits);
  x[0] = static_cast<float>(cell / kSize);
  x[1] = static_cast<float>(cell % kSize);
  for (int i = 0; i < kBits; ++i) x[2 + i] = static_cast<float>(k >> i & 1u);
}

std::unique_ptr<Environment> MakeFourRoom(
    std::string name, std::shared_ptr<const FourRoomWorld> world) {
  if (world == nullptr) world = FourRoomWorld::Shared();
  EnvSpec spec;
  spec.name = std::move(name);
  spec.obs_dim = kFourRoomObsDim;
  spec.num_actions = kNumActions;
  spec.feature_dim = kD;
  spec.num_states = world->num_states();
  spec.max_steps = kFourRoomMaxSteps;
  spec.gamma = kFourRoomGamma;
  std::shared_ptr<const TabularModel> model = world->model();
  StateEncoder encoder = [world](int state, std::span<float> x) {
    world->Encode(state, x);
  };
  return std::make_unique<TabularEnv>(std::move(model), std::move(spec),
                                      std::move(encoder));
}

}  // namespace dsf
