#include "spikeservo/snn_learner/training_progress.hpp"

#include <fmt/format.h>

#include <algorithm>

namespace spikeservo::learner {

using Clock = std::chrono::steady_clock;

std::string training_start_line(const LearnerConfig& cfg, const SnnLearner& learner) {
  return fmt::format("training {} episodes (curriculum {} -> {} steps, DAgger beta {} per {}), seed {}, {} worker{}, run "
                     "dir {}",
                     cfg.episodes, cfg.curriculum.start_steps, cfg.curriculum.end_steps, cfg.dagger.beta,
                     to_string(cfg.dagger.mode), cfg.seed, cfg.workers, cfg.workers == 1 ? "" : "s",
                     learner.run_dir().string());
}

std::string training_end_line(const SnnLearner& learner, double elapsed_s) {
  return fmt::format("trained {} episodes ({} attempts dropped) in {:.1f} s; weights: {}", learner.trainer().episodes(),
                     learner.dropped_attempts(), elapsed_s, (learner.checkpoint_dir() / "latest.safetensors").string());
}

std::string training_stopped_line(const SnnLearner& learner) {
  return fmt::format("stopped at episode {} of {}; the last checkpoint is in {} (continue with --resume)",
                     learner.episodes_handled(), learner.config().episodes, learner.checkpoint_dir().string());
}

TrainingProgress::TrainingProgress(const LearnerConfig& config, std::uint32_t first, std::FILE* out, bool tty)
    : t0_(Clock::now()), out_(out), tty_(tty) {
  double steps_left = 0;
  for (std::uint32_t i = first; i < config.episodes; ++i) steps_left += curriculum_steps(config.curriculum, i, config.episodes);
  p_ = Progress{first, config.episodes, 0, steps_left, 0};
}

std::string TrainingProgress::extra(const EpisodeRecord& r) {
  return r.trained ? fmt::format("loss {:.4f}  rate {:.3f}  err {:.2f} m", r.loss.total, r.loss.rbar, r.final_error_m)
                   : std::string("episode skipped");
}

std::string TrainingProgress::detail(const EpisodeRecord& r) const {
  return fmt::format("episode {}/{} ETA {} {}", p_.done, p_.total, format_eta(p_), extra(r));
}

void TrainingProgress::handled(const EpisodeRecord& r) {
  ++p_.done;
  p_.steps_done += r.num_steps;
  p_.steps_left -= r.num_steps;
  const auto now = Clock::now();
  p_.elapsed_s = std::chrono::duration<double>(now - t0_).count();
  if (tty_) {
    if (now - last_shown_ < std::chrono::milliseconds(250) && p_.done < p_.total) return;
    std::fprintf(out_, "\r%s\033[K", format_progress(p_, extra(r), 120).c_str());
  } else {
    const std::uint32_t every = std::max<std::uint32_t>(1, p_.total / 20);
    if (p_.done % every != 0 && p_.done < p_.total) return;
    std::fprintf(out_, "%s\n", format_progress(p_, extra(r), 120).c_str());
  }
  std::fflush(out_);
  last_shown_ = now;
}

void TrainingProgress::finish() {
  if (tty_) std::fputc('\n', out_);
  std::fflush(out_);
}

}  // namespace spikeservo::learner
