#include "spikeservo/common/config.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string_view>

namespace spikeservo::config {
namespace {

using ::testing::HasSubstr;

enum class Mode { Fast, Slow };
std::string_view to_string(Mode m) { return m == Mode::Fast ? "fast" : "slow"; }
bool parse_config_enum(std::string_view s, Mode& m) {
  if (s == "fast") m = Mode::Fast;
  else if (s == "slow") m = Mode::Slow;
  else return false;
  return true;
}

struct Gains {
  double kp = 1.0;
  double ki = 0.0;
  template <class V>
  void visit(V& v) {
    v("kp", kp);
    v("ki", ki);
  }
  void validate(const Checker& at) const {
    at.non_negative("kp", kp);
    at.in_range("ki", ki, 0.0, 10.0);
  }
};

struct Sample {
  int count = 3;
  std::uint32_t steps = 10;
  bool enabled = true;
  std::string name = "x";
  Mode mode = Mode::Fast;
  Eigen::Vector3d v{1.0, 2.0, 3.0};
  std::array<double, 2> pair{0.5, 0.5};
  Gains gains;
  template <class V>
  void visit(V& v_) {
    v_("count", count);
    v_("steps", steps);
    v_("enabled", enabled);
    v_("name", name);
    v_("mode", mode);
    v_("v", v);
    v_("pair", pair);
    v_("gains", gains);
  }
  void validate(const Checker& at) const { gains.validate(at.at("gains")); }
};

Sample parse(const std::string& yaml) { return from_yaml<Sample>(YAML::Load(yaml), "test.yaml"); }

std::string error_of(const std::string& yaml) {
  try {
    parse(yaml);
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "";
}

TEST(ConfigTest, EmptyDocumentYieldsDefaults) {
  const Sample s = parse("");
  EXPECT_EQ(s.count, 3);
  EXPECT_EQ(s.gains.kp, 1.0);
  EXPECT_EQ(s.mode, Mode::Fast);
}

TEST(ConfigTest, ReadsEveryFieldKind) {
  const Sample s = parse(
      "count: -4\nsteps: 7\nenabled: false\nname: hello\nmode: slow\nv: [4, 5, 6]\npair: [1, 2]\n"
      "gains: {kp: 2.5, ki: 0.5}\n");
  EXPECT_EQ(s.count, -4);
  EXPECT_EQ(s.steps, 7U);
  EXPECT_FALSE(s.enabled);
  EXPECT_EQ(s.name, "hello");
  EXPECT_EQ(s.mode, Mode::Slow);
  EXPECT_EQ(s.v, Eigen::Vector3d(4, 5, 6));
  EXPECT_EQ(s.pair[1], 2.0);
  EXPECT_EQ(s.gains.kp, 2.5);
  EXPECT_EQ(s.gains.ki, 0.5);
}

TEST(ConfigTest, UnknownKeyIsAnErrorNamingTheFullPathAndLine) {
  const std::string e = error_of("count: 1\ngains:\n  kp: 1\n  kd: 3\n");
  EXPECT_THAT(e, HasSubstr("unknown key 'gains.kd'"));
  EXPECT_THAT(e, HasSubstr("test.yaml:4"));
  EXPECT_THAT(e, HasSubstr("allowed here: ki, kp"));
}

TEST(ConfigTest, WrongTypeIsAnErrorNamingTheKey) {
  EXPECT_THAT(error_of("gains: {kp: fast}"), HasSubstr("gains.kp: expected a number, got 'fast'"));
  EXPECT_THAT(error_of("count: 1.5"), HasSubstr("count: expected a whole number"));
  EXPECT_THAT(error_of("steps: -1"), HasSubstr("steps: expected a non-negative whole number"));
  EXPECT_THAT(error_of("v: [1, 2]"), HasSubstr("v: expected a list of 3 numbers"));
  EXPECT_THAT(error_of("mode: medium"), HasSubstr("mode: unrecognised value 'medium'"));
  EXPECT_THAT(error_of("gains: 3"), HasSubstr("gains: expected a mapping"));
  EXPECT_THAT(error_of("enabled: maybe"), HasSubstr("enabled: expected true or false"));
  EXPECT_THAT(error_of("gains: {kp: .nan}"), HasSubstr("gains.kp: expected a finite number"));
}

TEST(ConfigTest, OutOfRangeValueIsAnErrorNamingTheKey) {
  const std::string e = error_of("gains: {ki: 11}");
  EXPECT_THAT(e, HasSubstr("test.yaml: gains.ki: must be in [0, 10] (got 11)"));
  EXPECT_THAT(error_of("gains: {kp: -1}"), HasSubstr("gains.kp: must be >= 0"));
}

TEST(ConfigTest, OverridesReplaceAndCreateNestedKeys) {
  YAML::Node root = YAML::Load("gains: {kp: 1}\n");
  apply_override(root, "gains.ki=2");
  apply_override(root, "gains.kp=4");
  apply_override(root, "v=[7, 8, 9]");
  const Sample s = from_yaml<Sample>(root, "t");
  EXPECT_EQ(s.gains.ki, 2.0);
  EXPECT_EQ(s.gains.kp, 4.0);
  EXPECT_EQ(s.v, Eigen::Vector3d(7, 8, 9));
}

TEST(ConfigTest, OverrideOfAMistypedKeyFailsLikeTheFileWould) {
  YAML::Node root(YAML::NodeType::Map);
  apply_override(root, "gains.kpp=1");
  EXPECT_THROW(from_yaml<Sample>(root, "t"), ConfigError);
  EXPECT_THROW(apply_override(root, "no_equals_sign"), ConfigError);
  EXPECT_THROW(apply_override(root, "a..b=1"), ConfigError);
  apply_override(root, "count=1");
  EXPECT_THROW(apply_override(root, "count.x=1"), ConfigError);  // count is a scalar, not a mapping
}

TEST(ConfigTest, ErrorsInOverridesNameTheFlagNotALine) {
  const std::vector<std::string> set{"gains.kd=1"};
  try {
    load_file<Sample>("", set);
    FAIL();
  } catch (const ConfigError& e) {
    EXPECT_THAT(e.what(), HasSubstr("<defaults> (--set gains.kd): unknown key 'gains.kd'"));
  }
  const std::vector<std::string> bad{"v=[1, x, 3]"};
  try {
    load_file<Sample>("", bad);
    FAIL();
  } catch (const ConfigError& e) {
    EXPECT_THAT(e.what(), HasSubstr("(--set v): v[1]: expected a number, got 'x'"));
  }
}

TEST(ConfigTest, MissingFileAndSyntaxErrorsNameTheFile) {
  try {
    load_file<Sample>("/nonexistent/spikeservo.yaml");
    FAIL();
  } catch (const ConfigError& e) {
    EXPECT_THAT(e.what(), HasSubstr("/nonexistent/spikeservo.yaml: config file not found"));
  }
  const auto path = std::filesystem::temp_directory_path() / "spikeservo_config_test_bad.yaml";
  std::ofstream(path) << "gains: {kp: 1\n";
  try {
    load_file<Sample>(path);
    FAIL();
  } catch (const ConfigError& e) {
    EXPECT_THAT(e.what(), HasSubstr("YAML syntax error"));
    EXPECT_THAT(e.what(), HasSubstr(path.string()));
  }
  std::filesystem::remove(path);
}

TEST(ConfigTest, WriterRoundTripsThroughTheReader) {
  Sample s = parse("mode: slow\ngains: {kp: 3}\nv: [0.25, 0, -1]");
  const Sample back = parse(to_yaml_string(s));
  EXPECT_EQ(back.mode, Mode::Slow);
  EXPECT_EQ(back.gains.kp, 3.0);
  EXPECT_EQ(back.v, s.v);
  EXPECT_EQ(back.pair, s.pair);
}

}  // namespace
}  // namespace spikeservo::config
