// The live viewer with the real services, checked by a client no one here wrote: Foxglove's
// @foxglove/ws-protocol client (tests/viewer_client, installed by deploy/setup.sh from its
// committed lockfile), during a lockstep episode started by `spikeservo episode`.

#include "spikeservo/common/process_tuning.hpp"
#include "spikeservo/testing/service_set.hpp"
#include "spikeservo/testing/subprocess.hpp"
#include "spikeservo/testing/temp_dir.hpp"

#include <sys/resource.h>
#include <unistd.h>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <filesystem>
#include <iostream>
#include <regex>

namespace spikeservo {
namespace {

using namespace std::chrono_literals;
using testing::ServiceSet;

std::filesystem::path client_dir() { return ServiceSet::source_dir() / "tests" / "viewer_client"; }

// The port the viewer reports in its log (it listens on any free one here).
int viewer_port(const ServiceSet& services) {
  const std::regex re(R"(ws://127\.0\.0\.1:(\d+))");
  for (int i = 0; i < 200; ++i) {
    std::smatch m;
    const std::string log = services.log("viewer");
    if (std::regex_search(log, m, re)) return std::stoi(m[1]);
    std::this_thread::sleep_for(100ms);
  }
  return 0;
}

// Starts physics (paced to 100 steps/s, so that a 600-step episode lasts seconds), the camera,
// the expert and the viewer (its image_downsample as given: the camera publishes 640 x 480), then
// runs the client's checks; returns its JSON line.
nlohmann::json run_client(bool allow_control, int image_downsample) {
  if (!std::filesystem::exists(client_dir() / "node_modules" / "@foxglove" / "ws-protocol")) {
    ADD_FAILURE() << "the viewer's test client is not installed: run deploy/setup.sh (npm ci in tests/viewer_client)";
    return {};
  }
  ServiceSet services({"physics", "expert", "camera", "viewer"},
                      {{"physics", "--set lockstep.max_steps_per_s=100"},
                       {"viewer", "--set port=0 --set image_downsample=" + std::to_string(image_downsample) +
                                      (allow_control ? " --allow-control" : "")}});
  EXPECT_TRUE(services.ok()) << services.up_result().out << services.up_result().err;
  if (!services.ok()) return {};
  const int port = viewer_port(services);
  EXPECT_GT(port, 0) << services.log("viewer");
  // Every thread of the viewer, Fast DDS's and the server's included, yields to the lockstep's
  // services (deploy/config/viewer.yaml's niceness, or this process's own if that is higher).
  const auto niceness = thread_niceness(services.pid("viewer"));
  const int expected = std::max(10, getpriority(PRIO_PROCESS, 0));
  EXPECT_GE(niceness.size(), 3U) << "the viewer's threads";
  for (const int n : niceness) EXPECT_EQ(n, expected) << "a viewer thread's niceness";
  // up.sh starts it in a session of its own: with autogroups, that session's niceness is what
  // weighs it against the services' sessions.
  const pid_t viewer = services.pid("viewer");
  EXPECT_EQ(getsid(viewer), viewer) << "up.sh starts the viewer in a session of its own";
  if (const auto group = autogroup_niceness(viewer); group && getsid(viewer) == viewer) {
    EXPECT_EQ(*group, 10) << "the viewer's autogroup";
  }
  testing::TempDir work("spikeservo-viewer");
  const std::string cmd = services.env_prefix() + " node " + (client_dir() / "check_viewer.mjs").string() +
                          " --url ws://127.0.0.1:" + std::to_string(port) + " --cli " +
                          (ServiceSet::build_dir() / "bin" / "spikeservo").string() + " --work " + work.path().string() +
                          " --control " + (allow_control ? "allowed" : "refused") + " --steps 600" +
                          " --image " + std::to_string(640 / image_downsample) + "x" + std::to_string(480 / image_downsample);
  const auto r = testing::run_command(cmd, 240s);
  EXPECT_EQ(r.exit_code, 0) << r.out << r.err << "\n--- viewer log\n" << services.log("viewer");
  try {
    return nlohmann::json::parse(r.out.substr(r.out.rfind('{')));
  } catch (const std::exception&) {
    ADD_FAILURE() << "the client printed no result: " << r.out << r.err;
    return {};
  }
}

TEST(ViewerTest, FoxglovesClientSeesEveryChannelTheFlightAndASwitchThatTookEffectAtAStep) {
  const auto j = run_client(/*allow_control=*/true, /*image_downsample=*/2);  // the shipped setting
  std::cout << "client: " << j.dump() << std::endl;
  ASSERT_FALSE(j.is_null());
  EXPECT_GE(j["compared"].get<int>(), 2) << j.dump();
  EXPECT_GT(j["images"].get<int>(), 0) << j.dump();
  ASSERT_TRUE(j["effective_step"].is_number()) << j.dump();
  EXPECT_GE(j["effective_step"].get<int>(), 60);
  EXPECT_GT(j["stalled_client_channels"].get<int>(), 0) << "the stalled client had subscribed";
}

TEST(ViewerTest, WithoutAllowControlAClientsSourceSelectIsRefusedAndTheSourceStaysFullSizeImagesToo) {
  const auto j = run_client(/*allow_control=*/false, /*image_downsample=*/1);
  std::cout << "client: " << j.dump() << std::endl;
  ASSERT_FALSE(j.is_null());
  EXPECT_TRUE(j["effective_step"].is_null()) << j.dump();
}

}  // namespace
}  // namespace spikeservo
