// Fault suite, files: corrupt config files for every service, corrupt or truncated checkpoints on
// resume and weights files for snn_inference and `spikeservo weights publish`, and a disk that
// fills up while the learner checkpoints. What must hold: a clear message naming the file, exit
// code 2 (bad config or input) or 1 (runtime failure), the file left as it was, and the previous
// checkpoint intact and resumable.

#include "spikeservo/dds/topics.hpp"
#include "spikeservo/snn/snn_checkpoint.hpp"
#include "spikeservo/testing/domain_lease.hpp"
#include "spikeservo/testing/service_control.hpp"
#include "spikeservo/testing/service_set.hpp"
#include "spikeservo/testing/test_client.hpp"

#include <fcntl.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <cstring>
#include <iostream>
#include <limits>
#include <set>

namespace spikeservo {
namespace {

using namespace std::chrono_literals;
using ::testing::HasSubstr;
using testing::ServiceSet;
using testing::TestClient;
using testing::shell_quote;

// Ways to break a file that held something valid: `good` is its content.
std::vector<std::pair<std::string, std::vector<std::uint8_t>>> corruptions(const std::vector<std::uint8_t>& good) {
  std::vector<std::pair<std::string, std::vector<std::uint8_t>>> out;
  out.emplace_back("empty", std::vector<std::uint8_t>{});
  out.emplace_back("truncated to half", std::vector<std::uint8_t>(good.begin(), good.begin() + static_cast<std::ptrdiff_t>(good.size() / 2)));
  out.emplace_back("truncated by one byte", std::vector<std::uint8_t>(good.begin(), good.end() - 1));
  std::vector<std::uint8_t> junk(good.size());
  std::uint32_t x = 12345;
  for (auto& b : junk) b = static_cast<std::uint8_t>((x = x * 1103515245U + 12345U) >> 16);
  out.emplace_back("random bytes", junk);
  auto huge = good;
  for (int k = 0; k < 8; ++k) huge[static_cast<std::size_t>(k)] = 0xFF;
  out.emplace_back("header length 2^64-1", huge);
  auto header = good;
  header[9] = '}';  // the JSON header no longer parses
  out.emplace_back("broken JSON header", header);
  auto nan = good;
  const float q = std::numeric_limits<float>::quiet_NaN();
  std::memcpy(nan.data() + nan.size() - sizeof q, &q, sizeof q);  // the last value of the last tensor
  out.emplace_back("a NaN weight", nan);
  return out;
}

struct ConfigCase {
  std::string service;  // binary spikeservo_<service>, or the CLI
  std::string numeric;  // a YAML document with a non-finite or out-of-range number
};

// Every service with a config file: unparsable, unknown key, not a map, binary junk, a number
// that is not one, and the same for the shared world file.
TEST(FaultSuite, ACorruptConfigOrWorldFileStopsEveryServiceAtOnceWithAClearMessage) {
  testing::DomainLease lease;
  testing::TempDir dir;
  const std::vector<ConfigCase> cases{
      {"physics", "control_period_s: .nan\n"},
      {"expert", "kp: [.inf, 1.5, 2.0]\n"},
      {"camera", "intrinsics:\n  width_px: -640\n"},
      {"snn_inference", "model:\n  neurons: 0\n"},
      {"snn_learner", "sample_grace_s: .nan\n"},
      {"cli", "connect_timeout_s: -.inf\n"},
  };
  const std::vector<std::pair<std::string, std::string>> generic{
      {"unparsable", "lockstep: [1, 2\n  : :\n"},
      {"unknown key", "no_such_key: 1\n"},
      {"a list, not a map", "- 1\n- 2\n"},
      {"binary junk", std::string("\x01\x02\xff\xfe\x00\x7f:\x80\x81", 10) + "\n"},
  };
  int tried = 0;
  for (const auto& c : cases) {
    auto docs = generic;
    docs.emplace_back("a bad number", c.numeric);
    for (const auto& [what, text] : docs) {
      for (const bool world : {false, true}) {
        const auto file = dir / (c.service + (world ? "-world" : "") + ".yaml");
        testing::write_bytes(file, std::vector<std::uint8_t>(text.begin(), text.end()));
        const std::string flag = (world ? " --world " : " --config ") + shell_quote(file.string());
        const std::string cmd = c.service == "cli" ? testing::bin_path("spikeservo") + flag + " status"
                                                   : testing::bin_path("spikeservo_" + c.service) + flag;
        // Those keys are not world keys; snn_inference reads no world file (it flies from Features).
        if (world && (what == "a bad number" || c.service == "snn_inference")) continue;
        const auto r = testing::run_command("SPIKESERVO_DOMAIN=" + std::to_string(lease.id()) + " " + cmd, 15s);
        ++tried;
        EXPECT_FALSE(r.timed_out) << c.service << " started with a " << what << " file";
        EXPECT_EQ(r.exit_code, 2) << c.service << " " << what << (world ? " (world)" : "") << ": " << r.out << r.err;
        EXPECT_THAT(r.err, HasSubstr("config error: ")) << c.service << " " << what;
        EXPECT_THAT(r.err, HasSubstr(file.string())) << c.service << " " << what << ": the message names the file";
      }
    }
    // A config file that is not there, or is a directory.
    for (const auto& path : {dir / "missing.yaml", dir.path()}) {
      const std::string flag = " --config " + shell_quote(path.string());
      const auto r = testing::run_command("SPIKESERVO_DOMAIN=" + std::to_string(lease.id()) + " " +
                                              (c.service == "cli" ? testing::bin_path("spikeservo") + flag + " status"
                                                                  : testing::bin_path("spikeservo_" + c.service) + flag),
                                          30s);
      ++tried;
      EXPECT_EQ(r.exit_code, 2) << c.service << " " << path << ": " << r.err;
      EXPECT_THAT(r.err, HasSubstr(path.string())) << c.service;
    }
  }
  ::testing::Test::RecordProperty("faults_injected", tried);
  std::cout << "[fault] inputs tried: " << tried << " corrupt config and world files\n";
}

TEST(FaultSuite, ACorruptWeightsFileIsRefusedBySnnInferenceAndByWeightsPublishBeforeAnythingStarts) {
  testing::DomainLease lease;
  testing::TempDir dir;
  const auto good = dir / "good.safetensors";
  ASSERT_EQ(testing::run_command(testing::bin_path("spikeservo-snn") + " init --seed 4 --out " + shell_quote(good.string())).exit_code, 0);
  const auto blob = testing::read_bytes(good);
  auto cases = corruptions(blob);
  std::string tail(R"({"__metadata__":{"format":"gradient"}})");
  cases.emplace_back("another format", std::vector<std::uint8_t>(tail.begin(), tail.end()));
  int tried = 0;
  const std::string env = "SPIKESERVO_DOMAIN=" + std::to_string(lease.id()) + " ";
  for (const auto& [what, bytes] : cases) {
    const auto file = dir / "bad.safetensors";
    testing::write_bytes(file, bytes);
    const auto inference = testing::run_command(env + testing::bin_path("spikeservo_snn_inference") + " --weights " +
                                                    shell_quote(file.string()), 30s);
    EXPECT_EQ(inference.exit_code, 2) << what << ": " << inference.err;
    EXPECT_THAT(inference.err, HasSubstr(file.string())) << what;
    const auto publish = testing::run_command(env + testing::bin_path("spikeservo") + " weights publish " +
                                                  shell_quote(file.string()) + " --version 3", 30s);
    EXPECT_EQ(publish.exit_code, 2) << what << ": " << publish.err;
    EXPECT_THAT(publish.err, HasSubstr(file.string())) << what;
    EXPECT_EQ(testing::read_bytes(file), bytes) << what << ": the file is left as it was";
    tried += 2;
  }
  ::testing::Test::RecordProperty("faults_injected", tried);
  std::cout << "[fault] inputs tried: " << tried << " corrupt weights files (snn_inference and weights publish)\n";
}

// Short training runs for the checkpoint cases: physics waits for the camera, as in training.
const std::vector<std::string> kTrainSet{"physics", "camera", "expert"};
const std::map<std::string, std::string> kTrainArgs{
    {"physics", "--set lockstep.await_features=true --set lockstep.max_steps_per_s=150"}};

std::string learner(const std::filesystem::path& dir, std::uint32_t episodes, const std::string& extra = "") {
  return testing::bin_path("spikeservo_snn_learner") + " --episodes " + std::to_string(episodes) +
         " --set curriculum.start_steps=40 --set curriculum.end_steps=40 --set snn.training.optimiser.lr=0.003" +
         " --set connect_timeout_s=30 --run-dir " + shell_quote(dir.string()) + extra;
}

std::set<std::string> names_in(const std::filesystem::path& dir) {
  std::set<std::string> s;
  for (const auto& e : std::filesystem::directory_iterator(dir)) s.insert(e.path().filename().string());
  return s;
}

TEST(FaultSuite, ACorruptOrTruncatedCheckpointIsRefusedOnResumeAndLeftUntouched) {
  ServiceSet services(kTrainSet, kTrainArgs);
  ASSERT_TRUE(services.ok()) << services.up_result().err;
  const auto env = services.env_prefix() + " ";
  const auto run = services.run_dir() / "train";
  const auto first = testing::run_command(env + learner(run, 2), 120s);
  ASSERT_EQ(first.exit_code, 0) << first.err;
  const auto state = run / "checkpoints" / "training_state.safetensors";
  const auto good = testing::read_bytes(state);
  ASSERT_FALSE(good.empty());
  const auto log_before = testing::read_bytes(run / "train_log.jsonl");
  int tried = 0;
  for (const auto& [what, bytes] : corruptions(good)) {
    testing::write_bytes(state, bytes);
    const auto files_before = names_in(run / "checkpoints");
    const auto r = testing::run_command(env + learner(run, 2, " --resume"), 60s);
    ++tried;
    EXPECT_EQ(r.exit_code, 1) << what << ": " << r.out << r.err;
    EXPECT_THAT(r.err, HasSubstr(state.string())) << what << ": the message names the checkpoint";
    EXPECT_EQ(testing::read_bytes(state), bytes) << what << ": the checkpoint is left as it was";
    EXPECT_EQ(names_in(run / "checkpoints"), files_before) << what;
    EXPECT_EQ(testing::read_bytes(run / "train_log.jsonl"), log_before) << what << ": the log is untouched";
  }
  // The published weights the checkpoint names: missing, then corrupt.
  testing::write_bytes(state, good);
  std::filesystem::path published;  // the one version the checkpoint names
  for (const auto& name : names_in(run / "checkpoints")) {
    if (name.starts_with("published-v")) published = run / "checkpoints" / name;
  }
  const auto published_good = testing::read_bytes(published);
  ASSERT_FALSE(published_good.empty());
  std::filesystem::remove(published);
  auto r = testing::run_command(env + learner(run, 2, " --resume"), 60s);
  ++tried;
  EXPECT_EQ(r.exit_code, 1) << r.err;
  EXPECT_THAT(r.err, HasSubstr(published.string() + " is missing"));
  testing::write_bytes(published, std::vector<std::uint8_t>(published_good.begin(), published_good.begin() + 100));
  r = testing::run_command(env + learner(run, 2, " --resume"), 60s);
  ++tried;
  EXPECT_NE(r.exit_code, 0) << r.err;
  EXPECT_THAT(r.err, HasSubstr(published.string()));
  // Repaired, the same run resumes (and has nothing left to do).
  testing::write_bytes(published, published_good);
  r = testing::run_command(env + learner(run, 2, " --resume"), 60s);
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_THAT(r.err, HasSubstr("resumed"));
  EXPECT_EQ(testing::read_bytes(state), good);
  ::testing::Test::RecordProperty("faults_injected", tried);
  std::cout << "[fault] inputs tried: " << tried << " corrupt checkpoints on resume\n";
}

// The learner runs in a mount namespace of its own with its run directory on a 4 MiB tmpfs (the
// test's namespace never sees that mount; it goes away with the process). Mid-episode the test
// fills that tmpfs; the next checkpoint fails. The files are copied out before the namespace goes.
TEST(FaultSuite, AFullDiskWhileCheckpointingLeavesThePreviousCheckpointIntactAndTheRunResumes) {
  if (geteuid() != 0) GTEST_SKIP() << "needs root for mount namespaces (CI runs as root)";
  ServiceSet services(kTrainSet, kTrainArgs);
  ASSERT_TRUE(services.ok()) << services.up_result().err;
  TestClient client(services.domain());
  ASSERT_TRUE(client.physics_matched(dds::topics::kState, true, 3));
  const auto env = services.env_prefix() + " ";
  const auto run = services.run_dir() / "train", saved = services.run_dir() / "saved";
  const auto inner_pid = services.run_dir() / "ns.pid";
  std::filesystem::create_directories(run);
  constexpr std::uint32_t kEpisodes = 6;
  const std::string q_run = shell_quote(run.string());
  const std::string script = "echo $$ > " + shell_quote(inner_pid.string()) + " && mount -t tmpfs -o size=4m tmpfs " +
                             q_run + " && { " + learner(run, kEpisodes) + "; rc=$?; rm -f " + q_run + "/filler; mkdir -p " +
                             shell_quote(saved.string()) + " && cp -a " + q_run + "/. " + shell_quote(saved.string()) +
                             "/; exit $rc; }";
  testing::BackgroundProcess ns(env + "unshare -m sh -c " + shell_quote(script), services.run_dir() / "ns.out",
                                services.run_dir() / "ns.err");
  // Mid-episode after two checkpoints: the learner is flying, not writing.
  pid_t pid = -1;
  std::filesystem::path view;  // the run directory as the learner's namespace sees it
  bool mid = false;
  const auto deadline = std::chrono::steady_clock::now() + 90s;
  while (!mid && std::chrono::steady_clock::now() < deadline && ns.running()) {
    if (pid <= 0) {
      std::ifstream(inner_pid) >> pid;
      view = "/proc/" + std::to_string(pid) + "/root" + run.string();
    }
    const auto s = client.next_state(1000ms);
    mid = pid > 0 && s && !s->terminal && s->step >= 5 && s->step < 25 &&
          testing::read_jsonl(view / "train_log.jsonl").size() >= 2;
  }
  ASSERT_TRUE(mid) << ns.err();
  const auto state_before = testing::read_bytes(view / "checkpoints" / "training_state.safetensors");
  const auto latest_before = testing::read_bytes(view / "checkpoints" / "latest.safetensors");
  const auto log_before = testing::read_jsonl(view / "train_log.jsonl");
  ASSERT_FALSE(state_before.empty());
  {  // fill the tmpfs
    const int fd = ::open((view / "filler").c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    ASSERT_GE(fd, 0) << std::strerror(errno);
    std::vector<char> block(65536, 'x');
    while (::write(fd, block.data(), block.size()) > 0) {
    }
    EXPECT_EQ(errno, ENOSPC);
    ::close(fd);
  }
  ::testing::Test::RecordProperty("faults_injected", 1);
  const int code = ns.wait(120s);
  const std::string err = ns.err();
  std::cout << "[fault] learner on a full disk: exit " << code << "\n" << err.substr(err.rfind("fatal") == std::string::npos ? 0 : err.rfind("fatal")) << "\n";
  EXPECT_EQ(code, 1) << err;
  EXPECT_THAT(err, HasSubstr("No space left on device"));
  EXPECT_THAT(err, HasSubstr("still holds the previous checkpoint"));
  ASSERT_TRUE(std::filesystem::exists(saved / "checkpoints")) << err;
  EXPECT_EQ(testing::read_bytes(saved / "checkpoints" / "training_state.safetensors"), state_before)
      << "the previous checkpoint survives byte for byte";
  EXPECT_EQ(testing::read_bytes(saved / "checkpoints" / "latest.safetensors"), latest_before);
  for (const auto& name : names_in(saved / "checkpoints")) {
    EXPECT_EQ(name.find(".tmp"), std::string::npos) << "a temporary file was left behind: " << name;
  }
  EXPECT_NO_THROW(snn::load_training_checkpoint(saved / "checkpoints" / "training_state.safetensors"));

  // Room again: the same run resumes from what survived and trains every planned episode.
  std::filesystem::copy(saved, run, std::filesystem::copy_options::recursive | std::filesystem::copy_options::overwrite_existing);
  const auto r = testing::run_command(env + learner(run, kEpisodes, " --resume"), 120s);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_THAT(r.err, HasSubstr("resumed"));
  std::set<std::uint32_t> trained;
  const auto log = testing::read_jsonl(run / "train_log.jsonl");
  for (const auto& l : log) {
    if (l["trained"].get<bool>()) {
      EXPECT_TRUE(trained.insert(l["index"].get<std::uint32_t>()).second) << l.dump();
    }
  }
  EXPECT_EQ(trained.size(), kEpisodes);
  ASSERT_GE(log.size(), log_before.size());
  for (std::size_t i = 0; i < log_before.size(); ++i) EXPECT_EQ(log[i], log_before[i]) << "line " << i;
}

}  // namespace
}  // namespace spikeservo
