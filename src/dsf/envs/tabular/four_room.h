// FourRoom (Barreto et al. 2017, as in the SFOLS reference and
// MO-Gymnasium's four-room-v0; docs/design.md §4.1).
//
// A 13×13 grid of four rooms (kFourRoomMap, row 0 at the top): `X` wall,
// `_` start, `G` goal, `.` free, a digit a shape of type 1, 2 or 3 (feature
// 0, 1 or 2). Actions: 0 left, 1 up, 2 right, 3 down. A move into a wall or
// off the grid stays put with φ = 0. Entering an uncollected shape gives the
// one-hot of its type and collects it; entering G gives φ = (1, 1, 1) and
// terminates. 200-step limit, γ = 0.95.
//
// A state is (cell, collected bits): the twelve shapes are numbered in
// reading order of the map (bit i = shape i). States are the reachable pairs
// in breadth-first order from (start, nothing collected), so the model is
// exact and the start is state 0. G cells are absorbing terminal states: a
// terminal outcome's next state is (G, bits), so the final observation shows
// the goal. Observation: (row, col, 12 collected bits as 0/1), obs_dim 14.
#ifndef DSF_ENVS_TABULAR_FOUR_ROOM_H_
#define DSF_ENVS_TABULAR_FOUR_ROOM_H_

#include <array>
#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "dsf/envs/environment.h"
#include "dsf/envs/tabular/tabular_model.h"

namespace dsf {

inline constexpr std::array<std::string_view, 13> kFourRoomMap = {
    "1....2X.....G",  //
    "......X......",  //
    "......1......",  //
    ".............",  //
    "......X......",  //
    "2....3X......",  //
    "XX3.XXXXX.1XX",  //
    "......X2....3",  //
    "......X......",  //
    ".............",  //
    "......2......",  //
    "......X......",  //
    "_.....X3....1",  //
};

inline constexpr int kFourRoomSize = 13;
inline constexpr int kFourRoomShapes = 12;
inline constexpr int kFourRoomFeatures = 3;
inline constexpr int kFourRoomObsDim = 2 + kFourRoomShapes;
inline constexpr int kFourRoomMaxSteps = 200;
inline constexpr double kFourRoomGamma = 0.95;

enum FourRoomAction {
  kFourRoomLeft = 0,
  kFourRoomUp = 1,
  kFourRoomRight = 2,
  kFourRoomDown = 3
};

// The shape number (bit) at (row, col), or -1 where there is no shape.
int FourRoomShapeAt(int row, int col);
// The feature index (type − 1) of a shape number.
int FourRoomShapeType(int shape);

// The reachable state space and the exact model, built once and shared
// (immutable) by every environment made from it.
class FourRoomWorld {
 public:
  // Enumerates the reachable states by BFS and builds the model (about
  // 0.6 M states; see four_room_test.cc for the count and the build time).
  static std::shared_ptr<const FourRoomWorld> Build();
  // The world shared within the process: built on first use and kept while
  // any caller holds it, so environments made together (training,
  // evaluation) share one model. Thread-safe; the world is immutable, so
  // sharing is invisible except in memory and time.
  static std::shared_ptr<const FourRoomWorld> Shared();

  const std::shared_ptr<const TabularModel>& model() const { return model_; }
  int num_states() const { return static_cast<int>(key_.size()); }

  // The state of (row, col, collected), or -1 if it is not reachable.
  int StateIndex(int row, int col, uint32_t collected) const;
  int Row(int state) const;
  int Col(int state) const;
  uint32_t Collected(int state) const;

  // Writes the observation of `state` into x ([kFourRoomObsDim]).
  void Encode(int state, std::span<float> x) const;

 private:
  FourRoomWorld() = default;

  std::shared_ptr<const TabularModel> model_;
  std::vector<uint32_t> key_;          // [S] cell << 12 | collected
  std::vector<int32_t> state_of_key_;  // [cells << 12] state or -1
};

// An environment on `world` (FourRoomWorld::Shared() when null); `name`
// becomes Spec().name.
std::unique_ptr<Environment> MakeFourRoom(
    std::string name = "four_room",
    std::shared_ptr<const FourRoomWorld> world = nullptr);

}  // namespace dsf

#endif  // DSF_ENVS_TABULAR_FOUR_ROOM_H_
