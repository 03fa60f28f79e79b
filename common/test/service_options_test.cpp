#include "spikeservo/common/service_options.hpp"

#include <gtest/gtest.h>

#include <cstdlib>

namespace spikeservo {
namespace {

class DomainEnvTest : public ::testing::Test {
 protected:
  void SetUp() override {
    unsetenv("SPIKESERVO_DOMAIN");
    unsetenv("ROS_DOMAIN_ID");
  }
  void TearDown() override { SetUp(); }
};

TEST_F(DomainEnvTest, FallsBackFromFlagToSpikeservoToRosToZero) {
  EXPECT_EQ(resolve_domain_id(std::nullopt), 0);
  setenv("ROS_DOMAIN_ID", "12", 1);
  EXPECT_EQ(resolve_domain_id(std::nullopt), 12);
  setenv("SPIKESERVO_DOMAIN", "34", 1);
  EXPECT_EQ(resolve_domain_id(std::nullopt), 34);
  EXPECT_EQ(resolve_domain_id(56), 56);
}

TEST_F(DomainEnvTest, InvalidValuesAreRejectedWithTheVariableName) {
  setenv("SPIKESERVO_DOMAIN", "7x", 1);
  try {
    resolve_domain_id(std::nullopt);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("SPIKESERVO_DOMAIN"), std::string::npos);
  }
  setenv("SPIKESERVO_DOMAIN", "233", 1);
  EXPECT_THROW(resolve_domain_id(std::nullopt), std::invalid_argument);
  EXPECT_THROW(resolve_domain_id(-1), std::invalid_argument);
}

TEST(ServiceOptionsTest, FlagsSelectFilesAndOverrides) {
  CLI::App app;
  ServiceOptions o;
  add_service_options(app, o, "physics");
  EXPECT_EQ(o.config_file.filename(), "physics.yaml");
  const char* argv[] = {"x", "--config", "/tmp/p.yaml", "--set", "a.b=1", "--set", "c=2", "--domain", "9"};
  app.parse(static_cast<int>(std::size(argv)), argv);
  EXPECT_EQ(o.config_file, "/tmp/p.yaml");
  ASSERT_EQ(o.overrides.size(), 2U);
  EXPECT_EQ(o.overrides[1], "c=2");
  EXPECT_EQ(o.domain_id, 9);
}

}  // namespace
}  // namespace spikeservo
