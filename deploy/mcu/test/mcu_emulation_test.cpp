// The exported policy built for the STM32F405 and run under QEMU (netduinoplus2, semihosting)
// prints exactly what the same harness prints when built for the host: the spike count and the
// commands' bit patterns at every step of a recorded evaluation (deploy/mcu/harness.c,
// docs/onboard.md). Skipped, saying why, only where the ARM toolchain or QEMU is absent.
#include <fmt/format.h>
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

namespace {

namespace fs = std::filesystem;

struct ProcessResult {
  int code = -1;
  std::string out, err;
};

std::string slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

class McuEmulation : public ::testing::Test {
 protected:
  void SetUp() override {
    std::string t = (fs::temp_directory_path() / "snn-mcu-test-XXXXXX").string();
    dir_ = ::mkdtemp(t.data());
  }
  void TearDown() override {
    std::error_code ec;
    fs::remove_all(dir_, ec);
  }
  ProcessResult run(const std::string& cmd, const std::string& name) const {
    const fs::path out = dir_ / (name + ".out"), err = dir_ / (name + ".err");
    const int status = std::system(fmt::format("{} </dev/null >{} 2>{}", cmd, out.string(), err.string()).c_str());
    return {WIFEXITED(status) ? WEXITSTATUS(status) : -1, slurp(out), slurp(err)};
  }
  fs::path dir_;
};

// Lines not starting with '#': the measurement lines exist on the emulated build only.
std::vector<std::string> policy_lines(const std::string& text, std::vector<std::string>* measurements = nullptr) {
  std::vector<std::string> out;
  std::istringstream in(text);
  for (std::string line; std::getline(in, line);) {
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.starts_with('#')) {
      if (measurements != nullptr) measurements->push_back(line);
    } else if (!line.empty()) {
      out.push_back(line);
    }
  }
  return out;
}

TEST_F(McuEmulation, Stm32f405BuildUnderQemuPrintsTheHostBuildsSpikesAndCommandsBitForBit) {
  if (std::string(SNN_MCU_SKIP_REASON) != "") GTEST_SKIP() << SNN_MCU_SKIP_REASON;
  ASSERT_TRUE(fs::exists(SNN_MCU_ELF)) << SNN_MCU_ELF << " was not built";

  const ProcessResult host = run(SNN_HOST_HARNESS, "host");
  ASSERT_EQ(host.code, 0) << host.err;
  // -icount shift=0: one instruction per virtual nanosecond, so SysTick counts instructions
  // (the measurement lines); the timeout only guards against a hang, the run takes about a second.
  const ProcessResult mcu = run(fmt::format("timeout -k 5 150 {} -M netduinoplus2 -display none -monitor none -serial null "
                                  "-semihosting-config enable=on,target=native -icount shift=0 -kernel {}",
                                  SNN_QEMU_ARM, SNN_MCU_ELF),
                      "mcu");
  ASSERT_EQ(mcu.code, 0) << "qemu-system-arm exited with " << mcu.code << " (124: timed out; 3: a fault)\n" << mcu.err;

  const std::vector<std::string> want = policy_lines(host.out);
  std::vector<std::string> measurements;
  const std::vector<std::string> got = policy_lines(mcu.out, &measurements);
  ASSERT_GE(want.size(), 100U) << "the recorded evaluation should give a few hundred steps";
  ASSERT_EQ(got.size(), want.size()) << mcu.out.substr(0, 2000);
  for (std::size_t k = 0; k < want.size(); ++k) {
    ASSERT_EQ(got[k], want[k]) << "first difference at output line " << k << " (step spikes vx vy vz)";
  }
  // The measurement the docs quote was taken: one SysTick reading per policy step.
  std::size_t ticks_lines = 0;
  for (const auto& m : measurements) ticks_lines += m.starts_with("#snn_ticks ") ? 1 : 0;
  EXPECT_EQ(ticks_lines, want.size());
}

}  // namespace
