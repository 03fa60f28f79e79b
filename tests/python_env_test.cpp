// The Python environment steps the services' own closed loop: one action sequence flown by
// spikeservo.VisualServoEnv, by `spikeservo episode --in-process --actions` and by the CLI as the
// EXTERNAL source of the physics and expert services over DDS gives the same States, bit for bit.

#include "spikeservo/testing/service_set.hpp"
#include "spikeservo/testing/subprocess.hpp"
#include "spikeservo/testing/temp_dir.hpp"

#include <fmt/format.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <cmath>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

namespace spikeservo {
namespace {

using testing::run_command;
using testing::ServiceSet;
using testing::TempDir;

std::vector<nlohmann::json> read_records(const std::filesystem::path& file) {
  std::ifstream in(file);
  std::vector<nlohmann::json> out;
  for (std::string line; std::getline(in, line);) {
    if (!line.empty()) out.push_back(nlohmann::json::parse(line));
  }
  return out;
}

TEST(PythonEnvTest, TheEnvironmentTheInProcessCliAndTheServicesFlyOneActionSequenceToTheSameStates) {
  TempDir dir;
  constexpr int kSteps = 80, kSeed = 5;
  {
    std::ofstream a(dir.path() / "actions.csv");
    a << "vx,vy,vz\n";
    for (int k = 0; k < kSteps; ++k) {
      a << fmt::format("{:.17g},{:.17g},{}\n", 0.3 * std::cos(0.05 * k), 0.2 * std::sin(0.07 * k), k < 40 ? -0.1 : 0.15);
    }
  }
  const std::string actions = (dir.path() / "actions.csv").string();
  const std::string bin = (ServiceSet::build_dir() / "bin" / "spikeservo").string();
  const std::string common = fmt::format("episode --seed {} --steps {} --episode-id 1 --actions {}", kSeed, kSteps, actions);

  // The 2 s deadline is the margin for the CLI's answers on a loaded machine: a missed one would
  // fly the watchdog and change the States.
  ServiceSet services({"physics", "expert"}, {{"physics", "--set lockstep.command_deadline_s=2"}});
  ASSERT_TRUE(services.ok()) << services.up_result().err;
  const auto over_dds = services.cli(common + " --record " + (dir.path() / "dds.jsonl").string());
  ASSERT_EQ(over_dds.exit_code, 0) << over_dds.err << services.log("physics");

  const auto in_process = run_command(bin + " " + common + " --in-process --record " + (dir.path() / "ip.jsonl").string());
  ASSERT_EQ(in_process.exit_code, 0) << in_process.err;

  const auto python = run_command(fmt::format(
      "PYTHONPATH={}/python {} {}/tests/tools/fly_actions.py --seed {} --steps {} --actions {} --record {}",
      ServiceSet::build_dir().string(), SPIKESERVO_PYTHON, ServiceSet::source_dir().string(), kSeed, kSteps, actions,
      (dir.path() / "py.jsonl").string()));
  ASSERT_EQ(python.exit_code, 0) << python.err;

  const auto dds = read_records(dir.path() / "dds.jsonl");
  const auto ip = read_records(dir.path() / "ip.jsonl");
  const auto py = read_records(dir.path() / "py.jsonl");
  ASSERT_EQ(dds.size(), kSteps + 1U);
  ASSERT_EQ(ip.size(), dds.size());
  ASSERT_EQ(py.size(), dds.size());
  for (std::size_t k = 0; k < dds.size(); ++k) {
    // Parsed, the numbers are the doubles physics computed: == is bit equality here.
    EXPECT_EQ(ip[k], dds[k]) << "in process against DDS, State " << k;
    // The Python info carries the record's first 13 fields (not the motors, counters and episode
    // context); those must match the DDS record's bit for bit.
    ASSERT_EQ(py[k].size(), 13U) << py[k].dump();
    for (const auto& [key, value] : py[k].items()) EXPECT_EQ(value, dds[k][key]) << "Python against DDS, State " << k << ", " << key;
  }
  EXPECT_EQ(dds.back()["terminal"], true);
  EXPECT_EQ(dds[1]["applied_v_W"][0], 0.3) << "row 0 answered State(0)";
  EXPECT_EQ(dds[10]["active_source"], "external");
}

}  // namespace
}  // namespace spikeservo
