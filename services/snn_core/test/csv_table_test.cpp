#include "spikeservo/snn/csv_table.hpp"

#include <gtest/gtest.h>

#include <array>

namespace spikeservo::snn {
namespace {

constexpr std::array<std::string_view, 3> kHeader{"vx", "vy", "vz"};

std::string error_of(std::string_view text) {
  try {
    (void)parse_csv(text, "Y.csv", kHeader);
  } catch (const CsvError& e) {
    return e.what();
  }
  return "accepted";
}

TEST(SnnCsv, ReadsOneColumnPerRowWithBlanksAndCrlfTolerated) {
  const auto m = parse_csv("vx, vy ,vz\r\n0.1,-2e-3,+3\r\n 4 ,5,6\n\n", "Y.csv", kHeader);
  ASSERT_EQ(m.rows(), 3);
  ASSERT_EQ(m.cols(), 2);
  EXPECT_EQ(m(0, 0), 0.1);
  EXPECT_EQ(m(1, 0), -2e-3);
  EXPECT_EQ(m(2, 0), 3.0);
  EXPECT_EQ(m(0, 1), 4.0);
}

TEST(SnnCsv, ErrorsNameFileLineAndColumn) {
  EXPECT_EQ(error_of(""), "Y.csv: empty file (expected the header 'vx,vy,vz')");
  EXPECT_EQ(error_of("vx,vy\n1,2\n"), "Y.csv:1: header is 'vx,vy', expected 'vx,vy,vz'");
  EXPECT_EQ(error_of("vx,vz,vy\n1,2,3\n"), "Y.csv:1: header is 'vx,vz,vy', expected 'vx,vy,vz'");
  EXPECT_EQ(error_of("vx,vy,vz\n"), "Y.csv: no data rows after the header");
  EXPECT_EQ(error_of("vx,vy,vz\n1,2,3\n1,2\n"), "Y.csv:3: 2 columns, expected 3 (vx,vy,vz)");
  EXPECT_EQ(error_of("vx,vy,vz\n1,2,3,4\n"), "Y.csv:2: 4 columns, expected 3 (vx,vy,vz)");
  EXPECT_EQ(error_of("vx,vy,vz\n1,abc,3\n"), "Y.csv:2: column 'vy' is not a number ('abc')");
  EXPECT_EQ(error_of("vx,vy,vz\n1,2,\n"), "Y.csv:2: column 'vz' is not a number ('')");
  EXPECT_EQ(error_of("vx,vy,vz\n1,2,3x\n"), "Y.csv:2: column 'vz' is not a number ('3x')");
  EXPECT_EQ(error_of("vx,vy,vz\nnan,2,3\n"), "Y.csv:2: column 'vx' is not finite ('nan')");
  EXPECT_EQ(error_of("vx,vy,vz\n1,2,3\n\n4,5,6\n"), "Y.csv:3: empty row");
}

TEST(SnnCsv, MissingFileIsNamed) {
  try {
    (void)read_csv("/nonexistent/O.csv", kHeader);
    FAIL();
  } catch (const CsvError& e) {
    EXPECT_STREQ(e.what(), "/nonexistent/O.csv: no such file");
  }
}

}  // namespace
}  // namespace spikeservo::snn
