#include "spikeservo/dds/node_directory.hpp"

#include "domain_test_fixture.hpp"
#include "spikeservo/dds/node_status_reporter.hpp"

#include <gtest/gtest.h>
#include <spikeservo/msg/CommandPubSubTypes.h>

#include <chrono>
#include <optional>
#include <thread>

namespace spikeservo::dds {
namespace {

namespace wire = spikeservo::msg;
using namespace std::chrono_literals;
using NodeDirectoryTest = DomainTest;

// Updates `nodes` until `node` has reported from participant `id` (its newest report), or 10 s.
bool wait_for_report(NodeDirectory& nodes, const std::string& node, const std::string& id) {
  const auto deadline = std::chrono::steady_clock::now() + 10s;
  while (std::chrono::steady_clock::now() < deadline) {
    nodes.update();
    if (const NodeReport* n = nodes.find(node); n != nullptr && n->participant == id) return true;
    std::this_thread::sleep_for(10ms);
  }
  return false;
}

template <class Pred>
bool eventually(Pred pred) {
  const auto deadline = std::chrono::steady_clock::now() + 10s;
  while (!pred()) {
    if (std::chrono::steady_clock::now() > deadline) return false;
    std::this_thread::sleep_for(10ms);
  }
  return true;
}

TEST_F(NodeDirectoryTest, AReaderMatchedANodeOnlyOnceItMatchedThatNodesParticipantNotAForeignWriter) {
  Participant expert_p(options("expert")), foreign_p(options("foreign")), learner_p(options("learner"));
  NodeDirectory nodes(learner_p);
  Reader<wire::CommandPubSubType> commands(learner_p, topics::kCommand, "w1", qos::kRecorder);
  Writer<wire::CommandPubSubType> foreign(foreign_p, topics::kCommand, "w1");
  ASSERT_TRUE(commands.wait_for_matched(1, 10s));
  NodeStatusReporter reporter(expert_p, "w1/expert");
  reporter.publish_now();
  ASSERT_TRUE(wait_for_report(nodes, "w1/expert", expert_p.id()));
  EXPECT_EQ(commands.matched_count(), 1) << "the foreign writer alone";
  EXPECT_FALSE(nodes.matched(commands, "w1/expert")) << "the expert reports, but its writer is not there yet";

  std::optional<Writer<wire::CommandPubSubType>> expert_commands;
  expert_commands.emplace(expert_p, topics::kCommand, "w1");
  ASSERT_TRUE(eventually([&] { return nodes.matched(commands, "w1/expert"); }));
  EXPECT_FALSE(nodes.matched(commands, "w1/snn_inference")) << "a node that never reported";
  EXPECT_FALSE(nodes.matched(commands, "expert")) << "another namespace's node of the same kind";

  expert_commands.reset();
  EXPECT_TRUE(eventually([&] { return !nodes.matched(commands, "w1/expert"); }))
      << "the expert's writer went; the foreign one still matches";
  EXPECT_EQ(commands.matched_count(), 1);
}

TEST_F(NodeDirectoryTest, ADuplicateThatReportsOnceDoesNotHideTheNodeThatRuns) {
  Participant expert_p(options("expert")), learner_p(options("learner"));
  NodeDirectory nodes(learner_p);
  Reader<wire::CommandPubSubType> commands(learner_p, topics::kCommand, "", qos::kRecorder);
  Writer<wire::CommandPubSubType> expert_commands(expert_p, topics::kCommand);
  NodeStatusReporter reporter(expert_p, "expert");
  reporter.publish_now();
  ASSERT_TRUE(wait_for_report(nodes, "expert", expert_p.id()));
  ASSERT_TRUE(eventually([&] { return nodes.matched(commands, "expert"); }));
  {
    Participant duplicate(options("expert-2"));  // as a second expert does before it refuses to run
    NodeStatusReporter second(duplicate, "expert");
    second.publish_now();
    ASSERT_TRUE(wait_for_report(nodes, "expert", duplicate.id()));
    EXPECT_TRUE(nodes.matched(commands, "expert")) << "the running expert's writer still counts";
  }
  EXPECT_TRUE(nodes.matched(commands, "expert"));
}

TEST_F(NodeDirectoryTest, ARestartedNodesNewestReportReplacesItsOldParticipant) {
  Participant learner_p(options("learner"));
  NodeDirectory nodes(learner_p);
  std::string first_id;
  {
    Participant first(options("physics-1"));
    NodeStatusReporter reporter(first, "physics");
    reporter.publish_now();
    first_id = first.id();
    ASSERT_TRUE(wait_for_report(nodes, "physics", first_id));
  }
  Participant second(options("physics-2"));
  NodeStatusReporter reporter(second, "physics");
  reporter.publish_now();
  ASSERT_NE(second.id(), first_id);
  EXPECT_TRUE(wait_for_report(nodes, "physics", second.id()));
  EXPECT_EQ(nodes.nodes().size(), 1U);
}

}  // namespace
}  // namespace spikeservo::dds
