// spikeservo_test_peer: a participant that multi-host tests start on a host of their own, as an
// intruder or as a control. It reads State, tries to create a Command writer and, if it may and
// --flood names episodes, floods them with commands (testing::CommandFlood). Until SIGTERM or
// SIGINT it rewrites a JSON report every 100 ms (atomically), and once more when it stops:
//   {"participant": "created" | "refused: ...", "command_writer": "created" | "refused: ...",
//    "commands_sent": N, "states_received": N, "state_writers_matched": N (most at once),
//    "command_readers_matched": N (most at once)}
// Exit code 0, or 3 when the participant itself was refused (the report says why). Like the
// services, it also stops when SPIKESERVO_EXIT_WITH_PID's process is gone (a killed test).
#include "spikeservo/common/paths.hpp"
#include "spikeservo/dds/endpoints.hpp"
#include "spikeservo/dds/participant.hpp"
#include "spikeservo/dds/shutdown_signal.hpp"
#include "spikeservo/dds/topics.hpp"
#include "spikeservo/dds/wait_set.hpp"
#include "spikeservo/msgs/adapters.hpp"
#include "spikeservo/testing/command_flood.hpp"

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>
#include <spikeservo/msg/CommandPubSubTypes.h>
#include <spikeservo/msg/StatePubSubTypes.h>

#include <signal.h>

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <memory>
#include <optional>
#include <string>
#include <vector>

namespace spikeservo {
namespace {

namespace wire = spikeservo::msg;
namespace fs = std::filesystem;

void write_report(const fs::path& file, const nlohmann::json& report) {
  const fs::path tmp = file.string() + ".tmp";
  std::ofstream(tmp) << report.dump() << "\n";
  fs::rename(tmp, file);
}

int run(int argc, char** argv) {
  CLI::App app("a participant on a host of its own: reads State, tries to command (tests only)");
  dds::ParticipantOptions options;
  options.name = "spikeservo/test_peer";
  std::vector<std::uint32_t> flood_ids;
  fs::path report_file;
  app.add_option("--domain", options.domain_id, "DDS domain")->required();
  app.add_option("--profile", options.profile, "participant profile")->capture_default_str();
  app.add_option("--profiles-file", options.profiles_file, "XML with the participant profile (default: the shipped one)");
  app.add_option("--identity", options.identity, "DDS-Security identity (secure profiles)");
  app.add_option("--keystore", options.security_dir, "DDS-Security keystore (secure profiles)");
  app.add_option("--flood", flood_ids, "episode ids to flood with commands, if a Command writer may be created")
      ->delimiter(',');
  app.add_option("--report", report_file, "JSON report, rewritten every 100 ms")->required();
  CLI11_PARSE(app, argc, argv);

  dds::ShutdownSignal shutdown;
  nlohmann::json report = {{"participant", "created"}, {"command_writer", "not tried"}, {"commands_sent", 0},
                           {"states_received", 0},     {"state_writers_matched", 0}, {"command_readers_matched", 0}};
  // The endpoints' QoS profiles are in the shipped file, whichever file holds the participant's.
  dds::load_profiles(dds_profiles_file());
  std::unique_ptr<dds::Participant> participant;
  try {
    participant = std::make_unique<dds::Participant>(options);
  } catch (const std::exception& e) {
    report["participant"] = std::string("refused: ") + e.what();
    write_report(report_file, report);
    return 3;
  }
  dds::Reader<wire::StatePubSubType> states(*participant, dds::topics::kState, {}, dds::qos::kStream);
  std::optional<dds::Writer<wire::CommandPubSubType>> commands;
  try {
    commands.emplace(*participant, dds::topics::kCommand);
    report["command_writer"] = "created";
  } catch (const std::exception& e) {
    report["command_writer"] = std::string("refused: ") + e.what();
  }
  std::optional<testing::CommandFlood> flood;
  if (commands && !flood_ids.empty()) {
    // Gently (a pause every 2 steps): the test shares two cores with the services it attacks.
    flood.emplace([&commands](const VelocityCommand& c) { commands->write(msgs::to_msg(c)); }, flood_ids, 2);
  }

  const char* watched_env = std::getenv("SPIKESERVO_EXIT_WITH_PID");
  const pid_t watched = watched_env != nullptr ? static_cast<pid_t>(std::atol(watched_env)) : 0;
  dds::WaitSet ws;
  ws.attach(states.data_condition()).attach(shutdown.guard());
  long received = 0;
  int state_writers = 0, command_readers = 0;
  wire::State m;
  auto next_report = std::chrono::steady_clock::now();
  while (!shutdown.requested() && (watched <= 0 || kill(watched, 0) == 0)) {
    ws.wait(std::chrono::milliseconds(100));
    while (states.take(m)) ++received;
    state_writers = std::max(state_writers, states.matched_count());
    if (commands) command_readers = std::max(command_readers, commands->matched_count());
    if (std::chrono::steady_clock::now() >= next_report) {
      report["commands_sent"] = flood ? flood->sent() : 0;
      report["states_received"] = received;
      report["state_writers_matched"] = state_writers;
      report["command_readers_matched"] = command_readers;
      write_report(report_file, report);
      next_report = std::chrono::steady_clock::now() + std::chrono::milliseconds(100);
    }
  }
  const long sent = flood ? flood->sent() : 0;
  flood.reset();  // stop flooding before the final count
  report["commands_sent"] = sent;
  report["states_received"] = received;
  report["state_writers_matched"] = state_writers;
  report["command_readers_matched"] = command_readers;
  write_report(report_file, report);
  return 0;
}

}  // namespace
}  // namespace spikeservo

int main(int argc, char** argv) { return spikeservo::run(argc, argv); }
