#include "spikeservo/cli/cli_core.hpp"

#include <fmt/format.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <unistd.h>

#include <algorithm>
#include <filesystem>
#include <fstream>

namespace spikeservo::cli {
namespace {

using ::testing::ElementsAre;
using ::testing::HasSubstr;

constexpr const char* kPhysicsId = "0f0000000000000000000001";
constexpr const char* kExpertId = "0f0000000000000000000002";
constexpr const char* kForeignId = "0f00000000000000000000ff";

// An endpoint that matched these participants.
EndpointReport endpoint(const char* topic, bool is_writer, std::vector<std::string> peers) {
  const auto n = static_cast<std::uint32_t>(peers.size());
  return {topic, is_writer, n, std::move(peers)};
}
std::vector<std::string> peers_if(bool matched, const char* id) {
  return matched ? std::vector<std::string>{id} : std::vector<std::string>{};
}
NodeReport physics(bool state_matched, bool command_matched) {
  return NodeReport{"physics", 1, "h", 1, 0, 0, 0, "",
                    {endpoint("rt/spikeservo/state", true, peers_if(state_matched, kExpertId)),
                     endpoint("rt/spikeservo/command", false, peers_if(command_matched, kExpertId)),
                     endpoint("rt/spikeservo/episode_request", false, {})},
                    kPhysicsId};
}
NodeReport expert(bool state_matched, bool command_matched) {
  return NodeReport{"expert", 2, "h", 1, 0, 0, 0, "",
                    {endpoint("rt/spikeservo/state", false, peers_if(state_matched, kPhysicsId)),
                     endpoint("rt/spikeservo/command", true, peers_if(command_matched, kPhysicsId))},
                    kExpertId};
}

TEST(MissingWiringTest, ReadyWhenEveryEndpointMatchedItsWantedPeers) {
  EXPECT_TRUE(missing_wiring({physics(true, true), expert(true, true)}, {"physics", "expert"}).empty());
  // Endpoints with no wanted peer (episode_request here) need no match.
  EXPECT_TRUE(missing_wiring({physics(false, false)}, {"physics"}).empty());
}

TEST(MissingWiringTest, AForeignEndpointOnTheTopicDoesNotStandInForAWantedNode) {
  // Physics's command reader matched one writer, but a foreign participant's: the count says
  // matched, the participant says not the expert.
  NodeReport p = physics(true, false);
  p.endpoints[1] = endpoint("rt/spikeservo/command", false, {kForeignId});
  const auto m = missing_wiring({p, expert(true, true)}, {"physics", "expert"});
  ASSERT_EQ(m.size(), 1U);
  EXPECT_THAT(m[0], HasSubstr("physics: reader rt/spikeservo/command has not matched expert (1 remote endpoints matched)"));
  p.endpoints[1].matched_participants.push_back(kExpertId);
  EXPECT_TRUE(missing_wiring({p, expert(true, true)}, {"physics", "expert"}).empty()) << "the expert and a foreigner";
}

TEST(MissingWiringTest, TwoEndpointsOfAPeerOnATopicNeedTwoMatchesNotJustItsParticipant) {
  NodeReport e = expert(true, true);
  e.endpoints.push_back(endpoint("rt/spikeservo/command", true, {kPhysicsId}));  // a second Command writer
  const auto m = missing_wiring({physics(true, true), e}, {"physics", "expert"});
  ASSERT_EQ(m.size(), 1U);
  EXPECT_THAT(m[0], HasSubstr("physics: reader rt/spikeservo/command matched 1 of 2 peers"));
}

TEST(MissingWiringTest, AFullParticipantListLeavesTheDecisionToTheCount) {
  // Foreign participants sort before the expert's and fill the list: the count decides.
  constexpr auto kFull = EndpointReport::kMaxListedParticipants;
  NodeReport p = physics(true, true);
  std::vector<std::string> foreigners;
  for (std::size_t i = 0; i < kFull; ++i) foreigners.push_back(fmt::format("0100000000000000000000{:02x}", i));
  p.endpoints[1] = endpoint("rt/spikeservo/command", false, foreigners);
  p.endpoints[1].matched = kFull + 1;
  EXPECT_TRUE(missing_wiring({p, expert(true, true)}, {"physics", "expert"}).empty());
  // One fewer listed, none the expert's: the list is whole, and it says the expert is missing.
  p.endpoints[1].matched_participants.pop_back();
  EXPECT_FALSE(missing_wiring({p, expert(true, true)}, {"physics", "expert"}).empty());
}

TEST(MissingWiringTest, ANodeWithoutAParticipantIdIsNotReady) {
  NodeReport e = expert(true, true);
  e.participant.clear();
  const auto m = missing_wiring({physics(true, true), e}, {"physics", "expert"});
  ASSERT_FALSE(m.empty());
  EXPECT_THAT(m[0], HasSubstr("expert: reports no DDS participant id"));
  EXPECT_EQ(std::count_if(m.begin(), m.end(), [](const std::string& l) { return l.find("participant id") != std::string::npos; }), 1)
      << "said once, not once per endpoint";
}

TEST(MissingWiringTest, NamesUnseenNodesAndHalfMatchedEndpoints) {
  EXPECT_THAT(missing_wiring({physics(true, true)}, {"physics", "expert"}), ElementsAre(HasSubstr("expert: not seen")));
  const auto m = missing_wiring({physics(true, false), expert(true, true)}, {"physics", "expert"});
  ASSERT_EQ(m.size(), 1U);
  EXPECT_THAT(m[0], HasSubstr("physics: reader rt/spikeservo/command has not matched expert (0 remote endpoints matched)"));
}

TEST(WorkerLinesTest, OneLinePerWorkerWithWhatItsPhysicsDoesAndWhichServicesAreUp) {
  NodeReport p1{"w1/physics", 1, "h", 2, 12, 40, 0, "", {}, ""};
  NodeReport c1{"w1/camera", 2, "h", 1, 0, 0, 0, "", {}, ""};
  NodeReport e2{"w2/expert", 3, "h", 1, 0, 0, 0, "", {}, ""};
  NodeReport plain{"physics", 4, "h", 1, 0, 0, 0, "", {}, ""};
  EXPECT_THAT(worker_lines({e2, plain, c1, p1}),
              ElementsAre("worker w1: running episode 12 step 40; physics, camera up; expert, snn_inference not seen",
                          "worker w2: no physics; expert up; physics, camera, snn_inference not seen"));
  EXPECT_TRUE(worker_lines({plain}).empty()) << "the set without namespaces has no worker lines";
}

TEST(EpisodeSummaryTest, HasTheFieldsTheIssueNamesFirst) {
  EpisodeSummaryInput in;
  in.request.seed = 3;
  in.request.source = CommandSource::Expert;
  in.status.episode_id = 9;
  in.status.outcome = EpisodeOutcome::Completed;
  in.status.steps_completed = 600;
  in.status.final_p_W = {2.0, 0.03, 0.84};
  in.status.missed_deadlines = 1;
  in.status.wall_time_s = 0.3;
  in.target_W = {2.0, 0.0, 0.8};
  const auto j = episode_summary(in);
  std::vector<std::string> keys;
  for (auto it = j.begin(); it != j.end(); ++it) keys.push_back(it.key());
  ASSERT_GE(keys.size(), 7U);
  EXPECT_THAT(std::vector(keys.begin(), keys.begin() + 7),
              ElementsAre("episode", "status", "steps", "final_error_m", "final_pos_m", "missed_deadlines",
                          "rejected_commands"));
  EXPECT_EQ(j["status"], "completed");
  EXPECT_NEAR(j["final_error_m"].get<double>(), 0.05, 1e-12);
  EXPECT_NEAR(j["steps_per_s"].get<double>(), 2000.0, 1e-9);
  EXPECT_EQ(j.dump().find('\n'), std::string::npos) << "one line";
}

// Every field of the record, and each number exactly (it parses back to the same double).
class ActionScriptTest : public ::testing::Test {
 protected:
  std::filesystem::path write(const std::string& text) {
    const auto p = std::filesystem::temp_directory_path() / ("spikeservo-actions-" + std::to_string(::getpid()) + "-" +
                                                              std::to_string(files_.size()) + ".csv");
    std::ofstream(p) << text;
    files_.push_back(p);
    return p;
  }
  void TearDown() override {
    for (const auto& f : files_) std::filesystem::remove(f);
  }
  std::vector<std::filesystem::path> files_;
};

TEST_F(ActionScriptTest, RowKAnswersStateKAndExtraRowsAreUnused) {
  const auto a = read_action_script(write("vx,vy,vz\n0.1,0.2,-0.1\n0.30000000000000004,0,0\n9,9,9\n"), 2);
  ASSERT_EQ(a.size(), 2U);
  EXPECT_EQ(a[0], Eigen::Vector3d(0.1, 0.2, -0.1));
  EXPECT_EQ(a[1].x(), 0.30000000000000004);
}

TEST_F(ActionScriptTest, ABadFileIsRefusedNamingTheFileAndWhy) {
  const auto short_file = write("vx,vy,vz\n0,0,0\n");
  EXPECT_THAT([&] { (void)read_action_script(short_file, 3); },
              ::testing::ThrowsMessage<std::invalid_argument>(HasSubstr("1 action rows for 3 steps")));
  const auto bad_header = write("x,y,z\n0,0,0\n");
  EXPECT_THAT([&] { (void)read_action_script(bad_header, 1); },
              ::testing::ThrowsMessage<std::invalid_argument>(HasSubstr("expected 'vx,vy,vz'")));
  const auto nan = write("vx,vy,vz\n0,nan,0\n");
  EXPECT_THAT([&] { (void)read_action_script(nan, 1); },
              ::testing::ThrowsMessage<std::invalid_argument>(HasSubstr(":2")));
  EXPECT_THAT([] { (void)read_action_script("/nonexistent/a.csv", 1); },
              ::testing::ThrowsMessage<std::invalid_argument>(HasSubstr("/nonexistent/a.csv")));
}

}  // namespace
}  // namespace spikeservo::cli
