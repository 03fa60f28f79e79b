#pragma once
// n environments stepped together on threads (oneTBB), as Gymnasium's vector API: one action per
// environment in, one observation per environment out. Each environment is its own closed loop
// with its own seed sequence (environment i: s + i, s + i + n, ...), so the results do not depend
// on the number of threads or on which thread flies which environment.

#include "spikeservo/env/servo_env.hpp"

#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <span>
#include <string_view>
#include <vector>

namespace spikeservo::env {

// Gymnasium's autoreset modes (gymnasium.vector.AutoresetMode):
//   NextStep: the step after an environment ended resets it and shows its first observation
//             (reward 0, neither terminated nor truncated; the action given for it is ignored).
//   SameStep: the step that ends an episode resets at once: it shows the new episode's first
//             observation, with the ended episode's last one kept as final_observation.
//   Disabled: an ended environment stays ended until reset() (of it alone, with a mask);
//             stepping it is an EnvStateError.
enum class AutoresetMode : std::uint8_t { NextStep, SameStep, Disabled };
std::optional<AutoresetMode> parse_autoreset_mode(std::string_view text);  // "next_step", "same_step", "disabled"

class VectorServoEnv {
 public:
  // threads = 0: one per environment, at most the machine's hardware threads.
  VectorServoEnv(const EnvSetup& setup, std::size_t n, std::size_t threads, std::optional<std::uint64_t> seed,
                 AutoresetMode mode);
  ~VectorServoEnv();
  VectorServoEnv(const VectorServoEnv&) = delete;
  VectorServoEnv& operator=(const VectorServoEnv&) = delete;

  // Resets every environment, or those whose `mask` entry is true (seed s: environment i flies
  // s + i).
  void reset(std::optional<std::uint64_t> seed = std::nullopt, std::span<const std::uint8_t> mask = {});
  // One step of every environment; actions_W holds n rows of (vx, vy, vz) [m/s]. Every action is
  // checked first: a non-finite one is a std::invalid_argument naming the environment, and no
  // environment has stepped. Before the first reset(): EnvStateError.
  void step(std::span<const double> actions_W);

  // Runs fn(i) for every environment on the threads (the Python module's and the evaluation's
  // parallel part).
  void for_each(const std::function<void(std::size_t)>& fn);

  [[nodiscard]] std::size_t size() const { return envs_.size(); }
  [[nodiscard]] std::size_t threads() const { return threads_; }
  [[nodiscard]] AutoresetMode mode() const { return mode_; }
  [[nodiscard]] ServoEnv& env(std::size_t i) { return *envs_[i]; }
  // What environment i shows after the last reset() or step() (SameStep: the new episode's first
  // observation with the ended one's reward and flags).
  [[nodiscard]] const EnvStep& at(std::size_t i) const { return shown_[i]; }
  // SameStep: environment i ended in the last step; its last step before the reset.
  [[nodiscard]] const std::optional<EnvStep>& final_step(std::size_t i) const { return final_[i]; }

 private:
  std::vector<std::unique_ptr<ServoEnv>> envs_;
  std::vector<EnvStep> shown_;
  std::vector<std::optional<EnvStep>> final_;
  std::size_t threads_;
  AutoresetMode mode_;
  bool reset_once_ = false;
  struct Pool;  // a oneTBB arena of `threads_` threads
  std::unique_ptr<Pool> pool_;
};

}  // namespace spikeservo::env
