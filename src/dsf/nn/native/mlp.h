// The native MLP of the SF network (docs/design.md §5.1, §10): in → H → ...
// → H → out with ReLU after every hidden layer, forward and backward on
// preallocated float32 buffers with direct sgemm calls.
//
// Parameters live in one flat buffer in the order and layout of
// SfNetwork's libtorch parameters() (torch::nn::Sequential of Linear):
// W_0 [H, in], b_0 [H], W_1 [H, H], b_1 [H], ..., W_L [out, H], b_L [out],
// row-major, so copying to and from libtorch is one memcpy per tensor and
// the optimizer, clipping and target updates are loops over one array.
// Layer l = 0..L−1 is hidden, layer L = hidden_layers the output layer.
#ifndef DSF_NN_NATIVE_MLP_H_
#define DSF_NN_NATIVE_MLP_H_

#include <cstdint>
#include <span>
#include <vector>

#include "dsf/core/rng.h"

namespace dsf::native {

struct MlpShape {
  int in = 1;             // O, input width
  int hidden = 1;         // H, width of every hidden layer
  int hidden_layers = 1;  // L >= 1 ReLU hidden layers
  int out = 1;            // A·D for the SF network
  bool operator==(const MlpShape&) const = default;

  // Linear layers, the output layer included: L + 1.
  int layers() const { return hidden_layers + 1; }
  int FanIn(int layer) const { return layer == 0 ? in : hidden; }
  int FanOut(int layer) const { return layer == hidden_layers ? out : hidden; }
  // Offsets of W_l and b_l in the flat buffer, and its length.
  int64_t WeightOffset(int layer) const;
  int64_t BiasOffset(int layer) const;
  int64_t NumParams() const;
};

// Aborts unless every size is >= 1.
void CheckMlpShape(const MlpShape& shape);

// Draws fresh parameters as torch::nn::Linear's reset_parameters does:
// W_l ~ U(−1/√fan_in, 1/√fan_in) (kaiming_uniform with a = √5) and b_l ~
// U(−1/√fan_in, 1/√fan_in), fan_in = FanIn(l), each layer's weight row by
// row then its bias, from rng (not bit-equal to libtorch's draws).
// REQUIRES: params.size() == shape.NumParams().
void InitMlp(const MlpShape& shape, Rng& rng, std::span<float> params);

// The hidden activations of up to max_rows inputs, h_l [rows, H] for l <
// L, kept from the forward pass for the backward pass. Row r of any prefix
// of rows sits at the same place, so a forward of 2B rows serves a backward
// of its first B.
class MlpActivations {
 public:
  MlpActivations(const MlpShape& shape, int max_rows);
  float* hidden(int layer) { return data_.data() + Offset(layer); }
  const float* hidden(int layer) const { return data_.data() + Offset(layer); }
  int max_rows() const { return max_rows_; }

 private:
  int64_t Offset(int layer) const;
  int hidden_layers_;
  int width_;
  int max_rows_;
  std::vector<float> data_;  // L × [max_rows, H]
};

// h_0 = ReLU(x W_0ᵀ + b_0), h_l = ReLU(h_{l−1} W_lᵀ + b_l) for l < L into
// acts. REQUIRES: x [rows, in]; 1 <= rows <= acts.max_rows().
void MlpHiddenForward(const MlpShape& shape, std::span<const float> params,
                      const float* x, int rows, MlpActivations& acts);

// out [rows, out] = h W_Lᵀ + b_L, the output layer on last hidden
// activations h [rows, H].
void MlpOutputForward(const MlpShape& shape, std::span<const float> params,
                      const float* h, int rows, float* out);

// The backward pass through the hidden layers. REQUIRES: d_last [rows, H]
// holds ∂loss/∂h_{L−1} (the gradient at the last hidden activations, after
// their ReLU) of a forward of x that left acts; d_last and scratch [rows, H]
// are overwritten. Writes ∂loss/∂W_l and ∂loss/∂b_l of every hidden layer l
// < L into grad (params' layout); the output layer's entries are left
// alone.
void MlpHiddenBackward(const MlpShape& shape, std::span<const float> params,
                       const float* x, int rows, const MlpActivations& acts,
                       float* d_last, float* scratch, std::span<float> grad);

// The whole network on one input, for acting: out [out] from x [in], with
// scratch [2H] (gemv instead of gemm).
void MlpForwardOne(const MlpShape& shape, std::span<const float> params,
                   const float* x, std::span<float> scratch, float* out);

// P networks of one shape stacked for batch-1 forwards (acting with GPI
// over a library): the first layers' weights as one [P·H, in] matrix, so
// that one product serves every network, and each later layer's P blocks
// [fan_out, H] back to back, one gemv each in one pass over the stack.
// At batch 1 a forward reads every weight once, so its cost grows with P
// as the bytes do (docs/design.md §10). Buffers are allocated by Assign;
// ForwardOne allocates nothing.
class StackedMlp {
 public:
  // The P = params.size() networks of `shape`, copied. REQUIRES: each
  // params[p].size() == shape.NumParams().
  void Assign(const MlpShape& shape,
              std::span<const std::span<const float>> params);

  // out [P, out] (network, output) for one input x [in].
  // REQUIRES: Assign with P >= 1 first.
  void ForwardOne(const float* x, std::span<float> out);

  int size() const { return num_; }
  const MlpShape& shape() const { return shape_; }

 private:
  MlpShape shape_;
  int num_ = 0;
  // layer l: weight [P, FanOut(l), FanIn(l)], bias [P, FanOut(l)]
  std::vector<std::vector<float>> weight_;
  std::vector<std::vector<float>> bias_;
  std::vector<float> a_, b_;  // [P·H] activations
};

}  // namespace dsf::native

#endif  // DSF_NN_NATIVE_MLP_H_
