// Services on three "hosts": network namespaces joined by veth links to a bridge
// (deploy/netns.sh), a Fast DDS discovery server on the first, every participant its client
// over UDP. A short training and an evaluation run across them must see every step and end
// bit-identical to the same run on one host over shared memory.
#include "spikeservo/testing/netns_hosts.hpp"
#include "spikeservo/testing/service_set.hpp"
#include "spikeservo/testing/temp_dir.hpp"
#include "spikeservo/testing/training_run.hpp"

#include <gtest/gtest.h>
#include <unistd.h>

#include <map>
#include <set>
#include <string>

namespace spikeservo {
namespace {

using testing::NetnsHosts;
using testing::ServiceSet;

TEST(MultiHostTest, TrainingAndEvaluationAcrossThreeHostsSeeEveryStepAndMatchTheSingleHostRunBitForBit) {
  if (geteuid() != 0) GTEST_SKIP() << "network namespaces need root (CI runs as root)";
  NetnsHosts hosts(3);
  ASSERT_EQ(hosts.up_result().exit_code, 0) << hosts.up_result().err;
  // Nothing but each other is reachable: one route (the hosts' own subnet), one link besides lo.
  EXPECT_EQ(hosts.isolation_problems(), "");

  // physics and the discovery server on h1, camera and expert on h2, the SNN's services and the
  // operator on h3; every participant a discovery client over UDP.
  const std::map<std::string, std::string> placement = {
      {"SPIKESERVO_DDS_PROFILE", "spikeservo_discovery_client"},
      {"SPIKESERVO_DISCOVERY_SERVER", NetnsHosts::address(1) + ":11811"},
      {"SPIKESERVO_PLACE_DISCOVERY", hosts.ns("h1")},
      {"SPIKESERVO_PLACE_PHYSICS", hosts.ns("h1")},
      {"SPIKESERVO_PLACE_CAMERA", hosts.ns("h2")},
      {"SPIKESERVO_PLACE_EXPERT", hosts.ns("h2")},
      {"SPIKESERVO_PLACE_SNN_INFERENCE", hosts.ns("h3")},
      {"SPIKESERVO_PLACE_CLI", hosts.ns("h3")}};
  testing::TrainingRun spread;
  {
    ServiceSet services(testing::training_services(), testing::training_args(), placement);
    ASSERT_TRUE(services.ok()) << services.up_result().out << services.up_result().err << services.log("physics");
    std::map<std::string, std::string> netns_of;
    for (const char* svc : {"discovery", "physics", "camera", "expert", "snn_inference"}) {
      netns_of[svc] = testing::netns_of(services.pid(svc));
    }
    EXPECT_EQ(netns_of, (std::map<std::string, std::string>{{"discovery", hosts.ns("h1")},
                                                            {"physics", hosts.ns("h1")},
                                                            {"camera", hosts.ns("h2")},
                                                            {"expert", hosts.ns("h2")},
                                                            {"snn_inference", hosts.ns("h3")}}))
        << "each service ran on its host";
    spread = testing::train_and_evaluate(services, hosts.on("h3"));
  }
  ServiceSet local_services(testing::training_services(), testing::training_args());
  ASSERT_TRUE(local_services.ok()) << local_services.up_result().err;
  testing::expect_identical_runs(spread, testing::train_and_evaluate(local_services));
}

// Whole workers on hosts of their own: worker 1 on h2, worker 2 on h3, the discovery server, the
// learner and the evaluator on h1. The training and the evaluation over two workers must equal
// the same ones with two closed loops in one process (which WorkersTest shows equal to two
// workers on one host over shared memory).
TEST(MultiHostTest, TwoWorkersOnTwoHostsTrainAndEvaluateExactlyAsTwoWorkersInOneProcess) {
  if (geteuid() != 0) GTEST_SKIP() << "network namespaces need root (CI runs as root)";
  NetnsHosts hosts(3);
  ASSERT_EQ(hosts.up_result().exit_code, 0) << hosts.up_result().err;
  const std::map<std::string, std::string> placement = {
      {"SPIKESERVO_DDS_PROFILE", "spikeservo_discovery_client"},
      {"SPIKESERVO_DISCOVERY_SERVER", NetnsHosts::address(1) + ":11811"},
      {"SPIKESERVO_PLACE_DISCOVERY", hosts.ns("h1")},
      {"SPIKESERVO_PLACE_W1", hosts.ns("h2")},
      {"SPIKESERVO_PLACE_W2", hosts.ns("h3")}};
  testing::TrainingRun spread;
  {
    ServiceSet services(testing::training_services(), testing::training_args(), placement, "--workers 2");
    ASSERT_TRUE(services.ok()) << services.up_result().out << services.up_result().err;
    for (const auto& [worker, host] : {std::pair{"w1", "h2"}, std::pair{"w2", "h3"}}) {
      for (const auto& svc : testing::training_services()) {
        EXPECT_EQ(testing::netns_of(services.pid(std::string(worker) + "/" + svc)), hosts.ns(host)) << worker << " " << svc;
      }
    }
    spread = testing::train_and_evaluate(services, hosts.on("h1"), "", 2);
  }
  std::set<std::string> flew;
  for (const auto& l : spread.trained) flew.insert(l.value("worker", std::string()));
  EXPECT_EQ(flew, (std::set<std::string>{"w1", "w2"})) << "both hosts' workers flew";
  const testing::TempDir dir("spikeservo-multihost");
  testing::expect_identical_runs(spread, testing::train_and_evaluate_in_process(dir.path(), 2));
}

}  // namespace
}  // namespace spikeservo
