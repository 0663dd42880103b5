#include "dsf/core/status.h"

#include <gtest/gtest.h>

namespace dsf {
namespace {

StatusOr<int> Half(int x) {
  if (x % 2) return Status::InvalidArgument("odd: " + std::to_string(x));
  return x / 2;
}

StatusOr<int> Quarter(int x) {
  DSF_ASSIGN_OR_RETURN(int h, Half(x));
  DSF_ASSIGN_OR_RETURN(int q, Half(h));
  return q;
}

TEST(StatusOr, PropagatesTheFirstError) {
  EXPECT_EQ(*Quarter(8), 2);
  const auto bad = Quarter(6);
  ASSERT_FALSE(bad.ok());
  EXPECT_EQ(bad.status().message(), "odd: 3");
  EXPECT_EQ(bad.status().WithContext("quarter").message(), "quarter: odd: 3");
}

TEST(Status, DefaultIsOk) {
  EXPECT_TRUE(Status().ok());
  EXPECT_FALSE(Status::NotFound("x").ok());
}

}  // namespace
}  // namespace dsf
