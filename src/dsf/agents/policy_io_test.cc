#include "dsf/agents/policy_io.h"

#include <gtest/gtest.h>
#include <torch/torch.h>

#include <bit>
#include <cmath>
#include <cstdint>
#include <limits>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include "dsf/agents/deep_policy.h"
#include "dsf/agents/tabular_dsf.h"
#include "dsf/agents/tabular_sf.h"
#include "dsf/agents/test_util.h"
#include "dsf/core/rng.h"

namespace dsf {
namespace {

std::string Write(const Policy& policy) {
  std::ostringstream out;
  const Status status = WritePolicy(policy, out);
  EXPECT_TRUE(status.ok()) << status.message();
  return out.str();
}

StatusOr<std::unique_ptr<Policy>> Read(const std::string& bytes) {
  std::istringstream in(bytes);
  return ReadPolicy(in);
}

// Equal bit patterns entry by entry (so -0.0 != 0.0 and NaN == same NaN).
void ExpectBitsEqual(std::span<const double> a, std::span<const double> b) {
  ASSERT_EQ(a.size(), b.size());
  for (size_t i = 0; i < a.size(); ++i) {
    ASSERT_EQ(std::bit_cast<uint64_t>(a[i]), std::bit_cast<uint64_t>(b[i]))
        << "entry " << i << ": " << a[i] << " vs " << b[i];
  }
}

// A table whose rows are mostly `init`, with a few random rows and some
// awkward values (signed zero, NaN, infinity, a denormal).
void Scribble(std::span<double> table, size_t row, Rng& rng) {
  const size_t rows = table.size() / row;
  for (size_t s = 1; s < rows; s += 3) {
    for (size_t k = 0; k < row; ++k) table[s * row + k] = rng.Normal();
  }
  table[0] = -0.0;
  table[1] = std::numeric_limits<double>::quiet_NaN();
  table[row] = std::numeric_limits<double>::infinity();
  table[table.size() - 1] = std::numeric_limits<double>::denorm_min();
}

TEST(PolicyIo, TabularSfRoundTripIsBitExact) {
  Rng rng(7);
  TabularSfPolicy policy(20, 4, 3, {0.2, 0.3, 0.5}, 1.5);
  Scribble(policy.mutable_psi_table(), 4 * 3, rng);

  StatusOr<std::unique_ptr<Policy>> read = Read(Write(policy));
  ASSERT_TRUE(read.ok()) << read.status().message();
  const auto* back = dynamic_cast<const TabularSfPolicy*>(read->get());
  ASSERT_NE(back, nullptr);
  EXPECT_EQ(back->num_states(), 20);
  EXPECT_EQ(back->NumActions(), 4);
  EXPECT_EQ(back->FeatureDim(), 3);
  EXPECT_EQ(back->NumQuantiles(), 0);
  ExpectBitsEqual(back->Task(), policy.Task());
  ExpectBitsEqual(back->psi_table(), policy.psi_table());
}

// The bytes of a little-endian u32, u64 or f64.
std::string Le32(uint32_t x) {
  std::string out(4, '\0');
  for (int i = 0; i < 4; ++i) out[i] = static_cast<char>((x >> (8 * i)) & 0xff);
  return out;
}
std::string Le64(uint64_t x) {
  std::string out(8, '\0');
  for (int i = 0; i < 8; ++i) out[i] = static_cast<char>((x >> (8 * i)) & 0xff);
  return out;
}
std::string LeDouble(double x) { return Le64(std::bit_cast<uint64_t>(x)); }

// The layout of policy_io.h, byte by byte, for S = 2, A = 1, D = 1 and
// ψ = (0, 2.5): both one-entry rows are constant, 0 and 2.5 tie once each,
// so the default entry is the smaller bit pattern, 0, and only state 1 is
// stored, as one run.
TEST(PolicyIo, TabularSfFileHasTheDocumentedBytes) {
  const std::vector<double> psi = {0.0, 2.5};
  const TabularSfPolicy policy(2, 1, 1, {1.0}, psi);
  const std::string expected =
      std::string("DSFPOLCY") + Le32(1) + Le32(1) +  // version, kind
      Le64(2) + Le64(1) + Le64(1) + Le64(0) +        // S, A, D, N
      LeDouble(1.0) + LeDouble(0.0) +                // w, default entry
      Le64(1) + Le64(1) + Le64(1) + LeDouble(2.5);   // 1 run: state 1, 1 row
  EXPECT_EQ(Write(policy), expected);
  StatusOr<std::unique_ptr<Policy>> read = Read(expected);
  ASSERT_TRUE(read.ok()) << read.status().message();
  std::vector<double> row(1);
  (*read)->Psi(testing::State(1), row);
  EXPECT_EQ(row[0], 2.5);
}

TEST(PolicyIo, TabularDsfRoundTripIsBitExact) {
  Rng rng(8);
  TabularDsfPolicy policy(10, 3, 2, 5, {0.9, 0.1}, -2.0);
  Scribble(policy.mutable_quantile_table(), 3 * 5 * 2, rng);

  StatusOr<std::unique_ptr<Policy>> read = Read(Write(policy));
  ASSERT_TRUE(read.ok()) << read.status().message();
  const auto* back = dynamic_cast<const TabularDsfPolicy*>(read->get());
  ASSERT_NE(back, nullptr);
  EXPECT_EQ(back->num_states(), 10);
  EXPECT_EQ(back->NumActions(), 3);
  EXPECT_EQ(back->FeatureDim(), 2);
  EXPECT_EQ(back->NumQuantiles(), 5);
  ExpectBitsEqual(back->Task(), policy.Task());
  ExpectBitsEqual(back->quantile_table(), policy.quantile_table());
  ExpectBitsEqual(back->EvalFractions().tau, policy.EvalFractions().tau);
  ExpectBitsEqual(back->EvalFractions().tau_hat,
                  policy.EvalFractions().tau_hat);
}

TEST(PolicyIo, DenseTableWithoutConstantRowsRoundTrips) {
  Rng rng(9);
  std::vector<double> psi(6 * 2 * 2);
  for (double& x : psi) x = rng.Uniform();
  const TabularSfPolicy policy(6, 2, 2, {0.5, 0.5}, psi);
  StatusOr<std::unique_ptr<Policy>> read = Read(Write(policy));
  ASSERT_TRUE(read.ok()) << read.status().message();
  ExpectBitsEqual(dynamic_cast<const TabularSfPolicy&>(**read).psi_table(),
                  psi);
}

TEST(PolicyIo, UntouchedFourRoomSizedTableIsSmall) {
  // FourRoom's shape (about 0.6M states, 4 actions, 3 features): 58 MB
  // dense. Two touched states cost two rows; the rest is one default entry.
  constexpr int kStates = 600000;
  TabularSfPolicy policy(kStates, 4, 3, {1.0 / 3, 1.0 / 3, 1.0 / 3}, 0.0);
  policy.mutable_psi_table()[5] = 1.0;
  policy.mutable_psi_table()[static_cast<size_t>(kStates - 1) * 12] = 2.0;
  const std::string bytes = Write(policy);
  EXPECT_LT(bytes.size(), 512u);

  StatusOr<std::unique_ptr<Policy>> read = Read(bytes);
  ASSERT_TRUE(read.ok()) << read.status().message();
  ExpectBitsEqual(dynamic_cast<const TabularSfPolicy&>(**read).psi_table(),
                  policy.psi_table());
}

TEST(PolicyIo, TruncatedStreamIsAnErrorAtEveryCut) {
  Rng rng(10);
  TabularDsfPolicy policy(5, 2, 2, 3, {0.4, 0.6}, 0.0);
  Scribble(policy.mutable_quantile_table(), 2 * 3 * 2, rng);
  const std::string bytes = Write(policy);
  for (size_t cut = 0; cut < bytes.size(); ++cut) {
    StatusOr<std::unique_ptr<Policy>> read = Read(bytes.substr(0, cut));
    ASSERT_FALSE(read.ok()) << "cut at " << cut;
    EXPECT_NE(read.status().message().find("truncated"), std::string::npos)
        << read.status().message();
  }
}

TEST(PolicyIo, GarbageAndBadHeadersAreErrorsThatSayWhy) {
  const TabularSfPolicy policy(3, 2, 2, {0.5, 0.5}, 0.0);
  const std::string good = Write(policy);

  auto message = [](const std::string& bytes) {
    StatusOr<std::unique_ptr<Policy>> read = Read(bytes);
    EXPECT_FALSE(read.ok());
    return read.ok() ? std::string() : read.status().message();
  };
  EXPECT_NE(message("this is not a policy at all, just text").find("magic"),
            std::string::npos);

  std::string version = good;
  version[8] = 9;  // the version's low byte
  EXPECT_NE(message(version).find("version 9"), std::string::npos);

  std::string kind = good;
  kind[12] = 99;  // the kind's low byte: no such kind
  EXPECT_NE(message(kind).find("kind 99"), std::string::npos);

  std::string states = good;
  for (int i = 16; i < 24; ++i) states[i] = 0;  // S = 0
  EXPECT_NE(message(states).find("size S = 0"), std::string::npos);

  std::string quantiles = good;
  quantiles[40] = 4;  // N = 4 for an SF policy
  EXPECT_NE(message(quantiles).find("N = 4"), std::string::npos);
}

TEST(PolicyIo, RunsOutsideTheTableAreErrors) {
  TabularSfPolicy policy(4, 1, 1, {1.0}, 0.0);
  policy.mutable_psi_table()[2] = 3.0;
  std::string bytes = Write(policy);
  // Header 48 bytes + w (8) + default (8) + run count (8), then the run's
  // first state: move it past S.
  bytes[72] = 9;
  StatusOr<std::unique_ptr<Policy>> read = Read(bytes);
  ASSERT_FALSE(read.ok());
  EXPECT_NE(read.status().message().find("passes S = 4"), std::string::npos)
      << read.status().message();
}

// A policy kind the format does not know.
class OpaquePolicy final : public Policy {
 public:
  int NumActions() const override { return 1; }
  int FeatureDim() const override { return 1; }
  int NumQuantiles() const override { return 0; }
  std::span<const double> Task() const override { return w_; }
  void Psi(const Observation& s, std::span<double> out) const override {}
  void Quantiles(const Observation& s, std::span<double> out) const override {}
  const Fractions& EvalFractions() const override { return fractions_; }

 private:
  std::vector<double> w_ = {1.0};
  Fractions fractions_;
};

TEST(PolicyIo, UnknownPolicyKindIsNotWritten) {
  std::ostringstream out;
  const Status status = WritePolicy(OpaquePolicy(), out);
  ASSERT_FALSE(status.ok());
  EXPECT_NE(status.message().find("cannot write this policy"),
            std::string::npos);
  EXPECT_TRUE(out.str().empty());
}

Observation Obs(std::vector<float> x) {
  Observation obs;
  obs.x = std::move(x);
  return obs;
}

TEST(PolicyIo, SfNetworkRoundTripGivesIdenticalPsi) {
  torch::manual_seed(21);
  SfNetworkConfig config{.hidden = 24, .hidden_layers = 3};
  const SfNetPolicy policy(SfNetwork(5, 4, 3, config), {0.2, 0.3, 0.5});
  const std::string bytes = Write(policy);

  // Reading builds a network but leaves libtorch's generator where it was.
  const torch::Tensor before = torch::rand({4});
  torch::manual_seed(22);
  const torch::Tensor expected_next = torch::rand({4});
  torch::manual_seed(22);
  StatusOr<std::unique_ptr<Policy>> read = Read(bytes);
  ASSERT_TRUE(read.ok()) << read.status().message();
  EXPECT_TRUE(torch::equal(torch::rand({4}), expected_next));

  const auto* back = dynamic_cast<const SfNetPolicy*>(read->get());
  ASSERT_NE(back, nullptr);
  EXPECT_EQ(back->Kind(), PolicyKind::kSfNet);
  EXPECT_EQ(back->network()->obs_dim(), 5);
  EXPECT_EQ(back->NumActions(), 4);
  EXPECT_EQ(back->FeatureDim(), 3);
  EXPECT_EQ(back->network()->config().hidden, 24);
  EXPECT_EQ(back->network()->config().hidden_layers, 3);
  ExpectBitsEqual(back->Task(), policy.Task());
  Rng rng(23);
  for (int k = 0; k < 5; ++k) {
    const Observation s =
        Obs({float(rng.Normal()), float(rng.Normal()), float(rng.Normal()),
             float(rng.Normal()), float(rng.Normal())});
    std::vector<double> want(12), got(12);
    policy.Psi(s, want);
    back->Psi(s, got);
    ExpectBitsEqual(got, want);
  }
}

TEST(PolicyIo, DsfNetworkRoundTripGivesIdenticalQuantilesAndPsi) {
  torch::manual_seed(31);
  DsfNetworkConfig config{.hidden = 16, .num_cosines = 8};
  const DsfNetPolicy policy(DsfNetwork(3, 2, 2, config), {0.6, 0.4},
                            /*eval_quantiles=*/5);
  StatusOr<std::unique_ptr<Policy>> read = Read(Write(policy));
  ASSERT_TRUE(read.ok()) << read.status().message();
  const auto* back = dynamic_cast<const DsfNetPolicy*>(read->get());
  ASSERT_NE(back, nullptr);
  EXPECT_EQ(back->Kind(), PolicyKind::kDsfNet);
  EXPECT_EQ(back->NumQuantiles(), 5);
  EXPECT_EQ(back->network()->config().hidden, 16);
  EXPECT_EQ(back->network()->config().num_cosines, 8);
  ExpectBitsEqual(back->Task(), policy.Task());
  ExpectBitsEqual(back->EvalFractions().tau_hat,
                  policy.EvalFractions().tau_hat);
  const Observation s = Obs({0.3f, -1.2f, 2.0f});
  std::vector<double> want(2 * 5 * 2), got(2 * 5 * 2);
  policy.Quantiles(s, want);
  back->Quantiles(s, got);
  ExpectBitsEqual(got, want);
  std::vector<double> psi_want(4), psi_got(4);
  policy.Psi(s, psi_want);
  back->Psi(s, psi_got);
  ExpectBitsEqual(psi_got, psi_want);
}

// An FQF policy keeps its proposal net: the same fractions for a state and
// the same quantiles and ψ there, bit for bit; a stream cut anywhere in the
// proposal's archive is an error.
TEST(PolicyIo, DsfNetworkWithAProposalRoundTripsItsFractions) {
  torch::manual_seed(37);
  DsfNetworkConfig config{.hidden = 16, .num_cosines = 8};
  FractionProposalNet proposal(
      16, FractionProposalConfig{.hidden = 12, .num_fractions = 5});
  const DsfNetPolicy policy(DsfNetwork(3, 2, 2, config), {0.6, 0.4}, proposal);
  const std::string bytes = Write(policy);
  StatusOr<std::unique_ptr<Policy>> read = Read(bytes);
  ASSERT_TRUE(read.ok()) << read.status().message();
  const auto* back = dynamic_cast<const DsfNetPolicy*>(read->get());
  ASSERT_NE(back, nullptr);
  EXPECT_TRUE(back->FractionsDependOnState());
  EXPECT_EQ(back->NumQuantiles(), 5);
  EXPECT_EQ(back->proposal()->hidden(), 12);
  ExpectBitsEqual(back->Task(), policy.Task());
  for (const Observation& s :
       {Obs({0.3f, -1.2f, 2.0f}), Obs({-2.0f, 0.5f, 0.1f})}) {
    std::vector<double> want(2 * 5 * 2), got(2 * 5 * 2);
    Fractions fw, fg;
    policy.QuantilesAt(s, want, &fw);
    back->QuantilesAt(s, got, &fg);
    ExpectBitsEqual(got, want);
    ExpectBitsEqual(fg.tau, fw.tau);
    ExpectBitsEqual(fg.tau_hat, fw.tau_hat);
    std::vector<double> psi_want(4), psi_got(4);
    policy.Psi(s, psi_want);
    back->Psi(s, psi_got);
    ExpectBitsEqual(psi_got, psi_want);
  }
  // the proposal's archive is the stream's tail
  for (size_t cut = bytes.size() - 200; cut < bytes.size(); cut += 13) {
    EXPECT_FALSE(Read(bytes.substr(0, cut)).ok()) << "cut at " << cut;
  }
}

TEST(PolicyIo, TruncatedOrOutOfRangeNetworkStreamsAreErrors) {
  torch::manual_seed(41);
  const SfNetPolicy policy(SfNetwork(2, 2, 2, SfNetworkConfig{.hidden = 4}),
                           {0.5, 0.5});
  const std::string bytes = Write(policy);
  // Every cut: in the header, in w, in the archive length or its bytes.
  for (size_t cut = 0; cut < bytes.size(); cut += 7) {
    StatusOr<std::unique_ptr<Policy>> read = Read(bytes.substr(0, cut));
    ASSERT_FALSE(read.ok()) << "cut at " << cut;
    EXPECT_NE(read.status().message().find("truncated"), std::string::npos)
        << "cut at " << cut << ": " << read.status().message();
  }
  // hidden (bytes 40..47) = 0.
  std::string zero_hidden = bytes;
  for (int i = 40; i < 48; ++i) zero_hidden[i] = 0;
  StatusOr<std::unique_ptr<Policy>> read = Read(zero_hidden);
  ASSERT_FALSE(read.ok());
  EXPECT_NE(read.status().message().find("hidden = 0 is out of range"),
            std::string::npos)
      << read.status().message();
}

}  // namespace
}  // namespace dsf
