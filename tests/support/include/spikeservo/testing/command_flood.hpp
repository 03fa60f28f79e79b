#pragma once
// An intruder that knows the episode ids and floods physics with commands for every step of them,
// as the expert and as EXTERNAL, steering away from the target at the speed limit, until it is
// destroyed. `send` publishes one command (on whatever participant the intruder has). After
// every `steps_per_pause` steps (all ids, both sources) it sleeps 1 ms: 50 is a flood of up to
// ~10^5 commands/s; 2 still covers all 601 steps of an episode in ~0.3 s, well within physics's
// 1 s command deadline, at a few percent of a core.

#include "spikeservo/common/types.hpp"

#include <atomic>
#include <chrono>
#include <cstdint>
#include <functional>
#include <stop_token>
#include <thread>
#include <utility>
#include <vector>

namespace spikeservo::testing {

class CommandFlood {
 public:
  CommandFlood(std::function<void(const VelocityCommand&)> send, std::vector<std::uint32_t> episode_ids,
               std::uint32_t steps_per_pause = 50)
      : send_(std::move(send)) {
    thread_ = std::jthread([this, ids = std::move(episode_ids), steps_per_pause](const std::stop_token& stop) {
      while (!stop.stop_requested()) {
        for (std::uint32_t k = 0; k <= kLastStep && !stop.stop_requested(); ++k) {
          for (std::uint32_t episode_id : ids) {
            for (CommandSource source : {CommandSource::Expert, CommandSource::External}) {
              VelocityCommand c;
              c.episode_id = episode_id;
              c.step = k;
              c.source = source;
              c.v_W = Eigen::Vector3d(-1.0, 1.0, -0.5);
              send_(c);
              ++sent_;
            }
          }
          if (k % steps_per_pause == 0) std::this_thread::sleep_for(std::chrono::milliseconds(1));
        }
      }
    });
  }
  CommandFlood(const CommandFlood&) = delete;
  CommandFlood& operator=(const CommandFlood&) = delete;

  [[nodiscard]] long sent() const { return sent_.load(); }

  static constexpr std::uint32_t kLastStep = 600;

 private:
  std::function<void(const VelocityCommand&)> send_;
  std::atomic<long> sent_{0};
  std::jthread thread_;  // declared last: stopped and joined before the rest goes
};

}  // namespace spikeservo::testing
