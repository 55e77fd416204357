#include "apps/retrace/telemetry_csv.h"

#include <cmath>
#include <string>

#include <gtest/gtest.h>

namespace retrace::cli {
namespace {

using namespace std::string_literals;

constexpr char kHeader[] = "image,timestamp,heading_deg,altitude_m\n";

Status Parse(const std::string& text, std::vector<TelemetryRow>* rows) {
  return ParseTelemetryCsv(text, "log.csv", rows);
}

TEST(TelemetryCsv, ReadsQuotesCrlfAndAByteOrderMark) {
  std::vector<TelemetryRow> rows;
  const std::string text =
      "\xEF\xBB\xBFimage,timestamp,heading_deg,altitude_m\r\n"
      "\"a,b.jpg\",0,90,1.5\r\n"
      "\r\n"
      "\"say \"\"hi\"\".jpg\", 1 , 91 , 1.6\r\n"
      "\"two\nlines.jpg\",2,,nan\n"
      "plain.jpg,3,92,1.7";
  ASSERT_TRUE(Parse(text, &rows).ok()) << Parse(text, &rows).ToString();
  ASSERT_EQ(rows.size(), 4u);
  EXPECT_EQ(rows[0].image, "a,b.jpg");
  EXPECT_EQ(rows[0].line, 2);
  EXPECT_EQ(rows[1].image, "say \"hi\".jpg");
  EXPECT_DOUBLE_EQ(rows[1].telemetry.heading_deg, 91);
  EXPECT_EQ(rows[2].image, "two\nlines.jpg");
  EXPECT_TRUE(std::isnan(rows[2].telemetry.heading_deg)) << "an empty field stays NaN";
  EXPECT_EQ(rows[3].line, 7) << "a quoted line break counts as a line";
}

TEST(TelemetryCsv, WrapsHeadingsAndRefusesAbsurdValuesNamingTheLine) {
  std::vector<TelemetryRow> rows;
  ASSERT_TRUE(Parse(kHeader + "a.jpg,0,-720,1\nb.jpg,1,370,1\nc.jpg,2,-90,1\n"s, &rows).ok());
  EXPECT_DOUBLE_EQ(rows[0].telemetry.heading_deg, 0);
  EXPECT_DOUBLE_EQ(rows[1].telemetry.heading_deg, 10);
  EXPECT_DOUBLE_EQ(rows[2].telemetry.heading_deg, 270);
  for (const std::string& bad :
       {"x.jpg,0,1e300,1"s, "x.jpg,0,90,-1e300"s, "x.jpg,5e300,90,1"s, "x.jpg,0,inf,1"s, "x.jpg,0,90,20000"s}) {
    const Status status = Parse(kHeader + "a.jpg,0,90,1\n"s + bad + "\n", &rows);
    EXPECT_EQ(status.code(), StatusCode::kInvalidArgument) << bad;
    EXPECT_NE(status.message().find("log.csv line 3"), std::string::npos) << status.message();
  }
}

TEST(TelemetryCsv, SaysWhatIsWrongWithABrokenFile) {
  std::vector<TelemetryRow> rows;
  Status status = Parse("image;timestamp;heading;altitude\n", &rows);
  EXPECT_NE(status.message().find("got 1 column(s)"), std::string::npos) << status.message();
  status = Parse(kHeader + "a.jpg,0\0,90,1\n"s, &rows);
  EXPECT_NE(status.message().find("not a CSV text file (a NUL byte on line 2)"), std::string::npos) << status.message();
  EXPECT_EQ(status.message().find('\0'), std::string::npos) << "binary bytes are never echoed";
  status = Parse(kHeader + "\"a.jpg,0,90,1\n"s, &rows);
  EXPECT_NE(status.message().find("never closed"), std::string::npos) << status.message();
  status = Parse(kHeader + "a.jpg,0,ninety,1\n"s, &rows);
  EXPECT_NE(status.message().find("line 2: 'ninety' is not a number (heading_deg)"), std::string::npos)
      << status.message();
  EXPECT_NE(Parse(kHeader, &rows).message().find("no rows"), std::string::npos);
  EXPECT_NE(Parse("", &rows).message().find("empty"), std::string::npos);
}

}  // namespace
}  // namespace retrace::cli
