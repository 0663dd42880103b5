#include "dsf/core/fields.h"

#include <gtest/gtest.h>

namespace dsf {
namespace {

struct Inner {
  double lr = 0.5;
  std::string loss = "both";
  void Fields(FieldVisitor& v) {
    v.Field("lr", lr, {.help = "step size", .min = 0.0, .min_exclusive = true,
                       .max = 1.0});
    v.Field("loss", loss, {.help = "loss", .choices = {"marginal", "both"}});
  }
};

struct Outer {
  std::vector<double> w = {0.5, 0.5};
  Inner inner;
  void Fields(FieldVisitor& v) {
    v.Field("w", w, {.help = "weights", .min = 0.0});
    v.BeginSection("inner", "nested");
    inner.Fields(v);
    v.EndSection();
  }
};

Status Validate(Outer& o) {
  return ValidateFields([&](FieldVisitor& v) { o.Fields(v); });
}

TEST(ValidateFields, AcceptsValuesInRange) {
  Outer o;
  EXPECT_TRUE(Validate(o).ok());
}

TEST(ValidateFields, NamesTheFieldByItsSectionPathAndTheAllowedValues) {
  Outer o;
  o.inner.lr = 0.0;
  EXPECT_EQ(Validate(o).message(),
            "inner.lr = 0 is out of range; allowed: (0, 1]");
  o = Outer();
  o.inner.loss = "huber";
  EXPECT_EQ(Validate(o).message(),
            "inner.loss = \"huber\" is not an allowed value; choose one of: "
            "marginal, both");
  o = Outer();
  o.w = {1.5, -0.5};
  EXPECT_EQ(Validate(o).message(),
            "w[1] = -0.5 is out of range; allowed: >= 0");
}

TEST(FieldNumberText, IsShortAndRoundTrips) {
  EXPECT_EQ(FieldNumberText(1.0), "1");
  EXPECT_EQ(FieldNumberText(0.25), "0.25");
  EXPECT_EQ(FieldNumberText(1e-10), "1e-10");
  EXPECT_EQ(FieldNumberText(0.1 + 0.2), "0.30000000000000004");
}

}  // namespace
}  // namespace dsf
