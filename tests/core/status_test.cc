#include "mimic/core/status.h"

#include <gtest/gtest.h>

namespace mimic {
namespace {

Result<int> ParsePositive(int v) {
  if (v <= 0) return InvalidArgument("field 'count': " + std::to_string(v) + " is not positive");
  return v;
}

Status Chain(int v) {
  MIMIC_RETURN_IF_ERROR(ParsePositive(v).status());
  return Status::Ok();
}

TEST(Status, CarriesCodeAndMessage) {
  const Status s = DataLoss("take.c3d: byte 1024: record runs past the section");
  EXPECT_FALSE(s.ok());
  EXPECT_EQ(s.code(), StatusCode::kDataLoss);
  EXPECT_EQ(s.ToString(), "DataLoss: take.c3d: byte 1024: record runs past the section");
  EXPECT_TRUE(Status::Ok().ok());
}

TEST(Result, HoldsValueOrError) {
  auto good = ParsePositive(3);
  ASSERT_TRUE(good.ok());
  EXPECT_EQ(*good, 3);
  EXPECT_TRUE(good.status().ok());
  auto bad = ParsePositive(-1);
  ASSERT_FALSE(bad.ok());
  EXPECT_EQ(bad.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(bad.status().message().find("count"), std::string::npos);
}

TEST(Status, ReturnIfErrorPropagates) {
  EXPECT_TRUE(Chain(1).ok());
  EXPECT_EQ(Chain(0).code(), StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace mimic
