#include "spikeservo/env/vector_servo_env.hpp"

#include <fmt/format.h>
#include <random>
#include <oneapi/tbb/blocked_range.h>
#include <oneapi/tbb/parallel_for.h>
#include <oneapi/tbb/task_arena.h>

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <thread>

namespace spikeservo::env {

std::optional<AutoresetMode> parse_autoreset_mode(std::string_view text) {
  if (text == "next_step") return AutoresetMode::NextStep;
  if (text == "same_step") return AutoresetMode::SameStep;
  if (text == "disabled") return AutoresetMode::Disabled;
  return std::nullopt;
}

struct VectorServoEnv::Pool {
  explicit Pool(int threads) : arena(threads) {}
  tbb::task_arena arena;
};

VectorServoEnv::VectorServoEnv(const EnvSetup& setup, std::size_t n, std::size_t threads,
                               std::optional<std::uint64_t> seed, AutoresetMode mode)
    : shown_(n), final_(n), mode_(mode) {
  if (n == 0) throw std::invalid_argument("a vector of environments needs n >= 1");
  const std::size_t hw = std::max<std::size_t>(1, std::thread::hardware_concurrency());
  // More threads than cores would only wait on each other (and oneTBB refuses the extra workers).
  threads_ = std::min({threads == 0 ? n : threads, n, hw});
  // Without a seed the environments still need distinct sequences: one draw, offset per environment.
  const std::uint64_t base = seed ? *seed : std::random_device{}();
  for (std::size_t i = 0; i < n; ++i) {
    envs_.push_back(std::make_unique<ServoEnv>(setup, base + i, n, static_cast<std::uint32_t>(i + 1),
                                               static_cast<std::uint32_t>(n)));
  }
  pool_ = std::make_unique<Pool>(static_cast<int>(threads_));
}

VectorServoEnv::~VectorServoEnv() = default;

void VectorServoEnv::for_each(const std::function<void(std::size_t)>& fn) {
  if (threads_ == 1) {
    for (std::size_t i = 0; i < envs_.size(); ++i) fn(i);
    return;
  }
  pool_->arena.execute([&] {
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, envs_.size(), 1), [&](const tbb::blocked_range<std::size_t>& r) {
      for (std::size_t i = r.begin(); i != r.end(); ++i) fn(i);
    });
  });
}

void VectorServoEnv::reset(std::optional<std::uint64_t> seed, std::span<const std::uint8_t> mask) {
  if (!mask.empty() && mask.size() != envs_.size()) {
    throw std::invalid_argument(fmt::format("reset_mask: expected {} entries, got {}", envs_.size(), mask.size()));
  }
  for_each([&](std::size_t i) {
    if (!mask.empty() && mask[i] == 0) return;
    final_[i].reset();
    shown_[i] = envs_[i]->reset(seed ? std::optional<std::uint64_t>(*seed + i) : std::nullopt);
  });
  reset_once_ = true;
}

void VectorServoEnv::step(std::span<const double> actions_W) {
  const std::size_t n = envs_.size();
  if (!reset_once_) throw EnvStateError("no episode yet: call reset() first");
  if (actions_W.size() != 3 * n) {
    throw std::invalid_argument(fmt::format("actions: expected {} values ({} environments x 3), got {}", 3 * n, n,
                                            actions_W.size()));
  }
  for (std::size_t i = 0; i < n; ++i) {
    for (std::size_t j = 0; j < 3; ++j) {
      if (!std::isfinite(actions_W[3 * i + j])) {
        throw std::invalid_argument(fmt::format("actions[{}] holds a non-finite value; no environment stepped", i));
      }
    }
    if (mode_ == AutoresetMode::Disabled && !envs_[i]->episode_open()) {
      throw EnvStateError(fmt::format("environment {} has ended (autoreset disabled): reset it first "
                                      "(reset(options={{'reset_mask': ...}}) resets only some)",
                                      i));
    }
  }
  for_each([&](std::size_t i) {
    ServoEnv& e = *envs_[i];
    final_[i].reset();
    if (!e.episode_open()) {  // NextStep: ended in the last step (or failed)
      shown_[i] = e.reset();
      return;
    }
    const Eigen::Vector3d a(actions_W[3 * i], actions_W[3 * i + 1], actions_W[3 * i + 2]);
    shown_[i] = e.step(a);
    if (mode_ == AutoresetMode::SameStep && shown_[i].done()) {
      final_[i] = shown_[i];
      shown_[i] = e.reset();  // the new episode's first observation, flagged as the end of the old
      shown_[i].reward = final_[i]->reward;
      shown_[i].terminated = final_[i]->terminated;
      shown_[i].truncated = final_[i]->truncated;
    }
  });
}

}  // namespace spikeservo::env
