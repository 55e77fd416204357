#include "retrace/core/status.h"

#include <gtest/gtest.h>

namespace retrace {
namespace {

TEST(Status, OkByDefault) {
  const Status status;
  EXPECT_TRUE(status.ok());
  EXPECT_EQ(status.ToString(), "OK");
}

TEST(Status, CarriesCodeAndMessageWithContext) {
  const Status status = Status::InvalidArgument("image is empty").WithContext("BRIEF");
  EXPECT_FALSE(status.ok());
  EXPECT_EQ(status.code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(status.message(), "BRIEF: image is empty");
  EXPECT_EQ(status.ToString(), "InvalidArgument: BRIEF: image is empty");
  EXPECT_TRUE(Status::Ok().WithContext("x").ok());
}

}  // namespace
}  // namespace retrace
