#pragma once
// One requester's view of one episode it asked physics for: the rule the learner's workers, the
// evaluator and `spikeservo episode` share. After the request, physics must report STARTED (or
// FINISHED) within `start`; until it does, the requester writes the same request again every
// `resend` (a request is volatile: one written while only some other reader had matched is lost,
// physics ignores a repeat of the running episode and refuses one of an episode that already
// ran); then FINISHED within `finish`;
// then the requester collects the episode's samples until they are all in or `grace` has passed.
// Clock-free: the caller passes `now`, so the rule is unit-tested without sleeping.

#include "spikeservo/common/types.hpp"

#include <algorithm>
#include <chrono>
#include <cstdint>
#include <optional>

namespace spikeservo {

class EpisodeProgress {
 public:
  using Clock = std::chrono::steady_clock;
  struct Limits {
    Clock::duration start;   // request -> STARTED
    Clock::duration finish;  // STARTED -> FINISHED
    Clock::duration grace;   // FINISHED -> every sample in
    Clock::duration resend = std::chrono::seconds(1);  // request -> the same request again, until STARTED
  };
  enum class Phase : std::uint8_t { Idle, AwaitingStart, Flying, Collecting, Done };
  enum class Ending : std::uint8_t {
    None,        // not done yet
    Finished,    // FINISHED came; finished() has it (samples complete, or the grace ran out)
    NotStarted,  // physics never started it: a broken set, not a bad episode
    Lost,        // started, but no FINISHED in time
  };

  void begin(std::uint32_t episode_id, Clock::time_point now, const Limits& limits) {
    id_ = episode_id;
    limits_ = limits;
    phase_ = Phase::AwaitingStart;
    ending_ = Ending::None;
    finished_.reset();
    deadline_ = now + limits.start;
    next_resend_ = now + limits.resend;
  }

  // Any EpisodeStatus; those of other episodes are ignored.
  void on_status(const EpisodeStatus& s, Clock::time_point now) {
    if (s.episode_id != id_ || phase_ == Phase::Idle || phase_ == Phase::Done) return;
    if (s.event == EpisodeEvent::Started && phase_ == Phase::AwaitingStart) {
      phase_ = Phase::Flying;
      deadline_ = now + limits_.finish;
    }
    if (s.event == EpisodeEvent::Finished && (phase_ == Phase::AwaitingStart || phase_ == Phase::Flying)) {
      finished_ = s;
      phase_ = Phase::Collecting;
      deadline_ = now + limits_.grace;
    }
  }

  // Advances on time, and on whether every sample of the finished episode is in.
  void update(Clock::time_point now, bool samples_complete) {
    if (phase_ == Phase::Collecting && samples_complete) return end(Ending::Finished);
    if (phase_ == Phase::Idle || phase_ == Phase::Done || now < deadline_) return;
    switch (phase_) {
      case Phase::AwaitingStart: return end(Ending::NotStarted);
      case Phase::Flying: return end(Ending::Lost);
      case Phase::Collecting: return end(Ending::Finished);
      default: return;
    }
  }

  // True once per `resend` while physics has not reported the episode: write the request again.
  bool resend_due(Clock::time_point now) {
    if (phase_ != Phase::AwaitingStart || limits_.resend <= Clock::duration::zero() || now < next_resend_) return false;
    next_resend_ = now + limits_.resend;
    return true;
  }

  [[nodiscard]] Phase phase() const { return phase_; }
  [[nodiscard]] bool done() const { return phase_ == Phase::Done; }
  [[nodiscard]] bool busy() const { return phase_ != Phase::Idle && phase_ != Phase::Done; }
  [[nodiscard]] Ending ending() const { return ending_; }
  [[nodiscard]] const std::optional<EpisodeStatus>& finished() const { return finished_; }
  [[nodiscard]] std::uint32_t episode_id() const { return id_; }
  // When update() (or resend_due()) must run next at the latest (for a WaitSet's wait_until).
  [[nodiscard]] Clock::time_point deadline() const {
    return phase_ == Phase::AwaitingStart && limits_.resend > Clock::duration::zero() ? std::min(deadline_, next_resend_)
                                                                                        : deadline_;
  }
  // Back to idle once the requester has taken the result.
  void reset() { phase_ = Phase::Idle; }

 private:
  void end(Ending e) {
    ending_ = e;
    phase_ = Phase::Done;
  }

  std::uint32_t id_ = 0;
  Limits limits_{};
  Phase phase_ = Phase::Idle;
  Ending ending_ = Ending::None;
  std::optional<EpisodeStatus> finished_;
  Clock::time_point deadline_{};
  Clock::time_point next_resend_{};
};

}  // namespace spikeservo
