#include "spikeservo/common/domain_json.hpp"

#include <gtest/gtest.h>

namespace spikeservo {
namespace {

TEST(DomainJsonTest, AStateWritesEveryFieldAndParsesBackToTheSameValue) {
  VehicleState s;
  s.episode_id = 7;
  s.step = 12;
  s.sim_time_s = 0.48000000000000004;
  s.body.p_W = {-1.404434795905527, 0.1 / 3.0, 1e-17};
  s.body.v_W = {0.25, -2.0 / 7.0, 3.0};
  s.body.q_WB = Eigen::Quaterniond(0.9, 0.1, -0.2, 0.3).normalized();
  s.body.omega_B = {1.0 / 9.0, 0.0, -5.5};
  s.applied_v_W = {0.35, -0.35, 0.1};
  s.active_source = CommandSource::External;
  s.terminal = true;
  s.crashed = true;
  s.out_of_bounds = false;
  s.watchdog_active = true;
  s.applied_source = CommandSource::Snn;
  s.applied_yaw_rate_radps = -0.125;
  s.motor_pwm = {1000.5, 2000.25, 30000.0, 65535.0};
  s.rotor_speed_radps = {1.0 / 3.0, 2.0, 3.5, 4.0};
  s.missed_deadlines = 3;
  s.rejected_commands = 2;
  s.episode = {1234567890123ULL, 600, 5};
  const auto j = nlohmann::json::parse(state_json(s).dump());
  EXPECT_EQ(j["episode_id"], 7);
  EXPECT_EQ(j["step"], 12);
  EXPECT_EQ(j["sim_time_s"].get<double>(), s.sim_time_s);
  for (int i = 0; i < 3; ++i) {
    EXPECT_EQ(j["p_W"][i].get<double>(), s.body.p_W[i]);
    EXPECT_EQ(j["v_W"][i].get<double>(), s.body.v_W[i]);
    EXPECT_EQ(j["omega_B"][i].get<double>(), s.body.omega_B[i]);
    EXPECT_EQ(j["applied_v_W"][i].get<double>(), s.applied_v_W[i]);
  }
  EXPECT_EQ(j["q_WB"][0].get<double>(), s.body.q_WB.w());
  EXPECT_EQ(j["q_WB"][1].get<double>(), s.body.q_WB.x());
  EXPECT_EQ(j["q_WB"][2].get<double>(), s.body.q_WB.y());
  EXPECT_EQ(j["q_WB"][3].get<double>(), s.body.q_WB.z());
  EXPECT_EQ(j["active_source"], "external");
  EXPECT_EQ(j["terminal"], true);
  EXPECT_EQ(j["crashed"], true);
  EXPECT_EQ(j["out_of_bounds"], false);
  EXPECT_EQ(j["watchdog"], true);
  EXPECT_EQ(j.size(), 21U);
  EXPECT_EQ(j["applied_source"], "snn");
  EXPECT_EQ(j["applied_yaw_rate_radps"].get<double>(), -0.125);
  for (int i = 0; i < 4; ++i) {
    EXPECT_EQ(j["motor_pwm"][i].get<double>(), s.motor_pwm[i]);
    EXPECT_EQ(j["rotor_speed_radps"][i].get<double>(), s.rotor_speed_radps[i]);
  }
  EXPECT_EQ(j["missed_deadlines"], 3);
  EXPECT_EQ(j["rejected_commands"], 2);
  EXPECT_EQ(j["episode_seed"].get<std::uint64_t>(), 1234567890123ULL);
  EXPECT_EQ(j["episode_steps"], 600);
}

TEST(DomainJsonTest, ASourceSwitchAndANodeReportWriteEveryField) {
  const SourceSwitch sw{CommandSource::Snn, CommandSource::Expert, 9, 151, -1, true, "viewer:pid 3 #1"};
  const auto j = nlohmann::json::parse(source_switch_json(sw).dump());
  EXPECT_EQ(j["source"], "snn");
  EXPECT_EQ(j["previous_source"], "expert");
  EXPECT_EQ(j["episode_id"], 9);
  EXPECT_EQ(j["effective_step"], 151);
  EXPECT_EQ(j["requested_step"], -1);
  EXPECT_EQ(j["late"], true);
  EXPECT_EQ(j["requested_by"], "viewer:pid 3 #1");
  NodeReport n{"w1/physics", 42,  "host", 2, 7, 300, 12.5, "episodes=1",
               {{"rt/w1/spikeservo/state", true, 3, {"0f00000000000000000000aa", "0f00000000000000000000bb"}}},
               "0f0000000000000000000001"};
  const auto k = nlohmann::json::parse(node_report_json(n).dump());
  EXPECT_EQ(k["node"], "w1/physics");
  EXPECT_EQ(k["pid"], 42);
  EXPECT_EQ(k["host"], "host");
  EXPECT_EQ(k["participant"], "0f0000000000000000000001");
  EXPECT_EQ(k["state"], "running");
  EXPECT_EQ(k["episode_id"], 7);
  EXPECT_EQ(k["step"], 300);
  EXPECT_EQ(k["uptime_s"].get<double>(), 12.5);
  EXPECT_EQ(k["detail"], "episodes=1");
  ASSERT_EQ(k["endpoints"].size(), 1U);
  EXPECT_EQ(k["endpoints"][0]["topic"], "rt/w1/spikeservo/state");
  EXPECT_EQ(k["endpoints"][0]["is_writer"], true);
  EXPECT_EQ(k["endpoints"][0]["matched"], 3);
  EXPECT_EQ(k["endpoints"][0]["matched_participants"],
            nlohmann::json::array({"0f00000000000000000000aa", "0f00000000000000000000bb"}));
}

}  // namespace
}  // namespace spikeservo
