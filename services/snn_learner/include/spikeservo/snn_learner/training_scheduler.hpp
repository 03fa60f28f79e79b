#pragma once
// The rules that keep training with N workers exact and deterministic given (seed, N), whatever
// the order in which workers finish:
//  - at most N plans are in flight, and plan i starts only once episode i - N has been handled
//    (trained or skipped), so the window is a function of the index, not of timing;
//  - plan i flies the weights version that was current right after episode i - N was handled
//    (for i < N: the version announced at the start), never "whatever was newest when it began";
//  - results are handed out for training in index order; one that finishes early waits in a
//    buffer for its predecessors;
//  - a retried plan, or one whose worker died, runs again with the same pin.
// With N = 1 this is today's serial loop: plan i flies the version published after i - 1.
// DDS-free and clock-free; the learner node and the in-process trainer drive it.

#include <cstdint>
#include <deque>
#include <map>
#include <optional>
#include <set>
#include <utility>
#include <vector>

namespace spikeservo::learner {

struct Assignment {
  std::uint32_t index = 0;           // the plan's position in the run
  std::uint32_t weights_version = 0;  // the SnnWeights version it must fly
};

template <class Result>
class TrainingScheduler {
 public:
  // `workers` >= 1 plans in flight; episodes [first, end) remain. `versions_after` are the
  // versions current after handling episodes first - workers .. first - 1 (oldest first; fewer
  // at the start of a run, where `announced` stands in for the missing ones).
  TrainingScheduler(std::uint32_t workers, std::uint32_t first, std::uint32_t end, std::uint32_t announced,
                    std::vector<std::uint32_t> versions_after = {})
      : workers_(workers < 1 ? 1 : workers), next_new_(first), next_handled_(first), end_(end) {
    const std::uint32_t known = static_cast<std::uint32_t>(versions_after.size());
    for (std::uint32_t k = 0; k < known; ++k) {
      if (first + k >= known) version_after_[first + k - known] = versions_after[k];
    }
    announced_ = announced;
  }

  // The version the first `workers` plans fly (and any plan whose predecessor's version is not
  // known): the one announced at the start. Set before the first next().
  void set_announced(std::uint32_t version) { announced_ = version; }

  [[nodiscard]] bool done() const { return next_handled_ >= end_; }
  [[nodiscard]] std::uint32_t next_to_handle() const { return next_handled_; }
  [[nodiscard]] std::size_t in_flight() const { return flying_.size(); }

  // The next plan a free worker should fly, if the window allows one: a plan to run again first
  // (lowest index), else the next new plan below next_to_handle() + workers.
  std::optional<Assignment> next() {
    std::uint32_t index = 0;
    if (!again_.empty()) {
      index = *again_.begin();
      again_.erase(again_.begin());
    } else if (next_new_ < end_ && next_new_ < next_handled_ + workers_) {
      index = next_new_++;
    } else {
      return std::nullopt;
    }
    flying_.insert(index);
    return Assignment{index, pinned_version(index)};
  }

  // The version plan `index` flies (fixed by its index).
  [[nodiscard]] std::uint32_t pinned_version(std::uint32_t index) const {
    if (index < workers_) return announced_;
    const auto it = version_after_.find(index - workers_);
    return it == version_after_.end() ? announced_ : it->second;
  }

  // A worker finished plan `index` (in any order).
  void finished(std::uint32_t index, Result r) {
    if (flying_.erase(index) == 0) return;  // not in flight: a stale or duplicate report
    results_.emplace(index, std::move(r));
  }
  // The worker flying `index` is gone: the plan runs again, on another worker, with its pin.
  void lost(std::uint32_t index) {
    if (flying_.erase(index) != 0) again_.insert(index);
  }

  // The next result in index order, if it is in (and the previous one has its verdict).
  std::optional<std::pair<std::uint32_t, Result>> ready() {
    if (awaiting_verdict_) return std::nullopt;  // handled() or retry() first
    const auto it = results_.find(next_handled_);
    if (it == results_.end()) return std::nullopt;
    std::pair<std::uint32_t, Result> out{it->first, std::move(it->second)};
    results_.erase(it);
    awaiting_verdict_ = true;
    return out;
  }
  // The verdict on the result ready() returned: handled (trained or skipped), with the version
  // current afterwards; or run it again (same pin).
  void handled(std::uint32_t version_now) {
    awaiting_verdict_ = false;
    version_after_[next_handled_] = version_now;
    ++next_handled_;
    // Only the last `workers` versions can still be pinned.
    while (!version_after_.empty() && version_after_.begin()->first + workers_ < next_handled_) {
      version_after_.erase(version_after_.begin());
    }
  }
  void retry() {
    awaiting_verdict_ = false;
    again_.insert(next_handled_);
  }

  // The versions current after handling the last `workers` episodes, oldest first: what a
  // checkpoint stores so that a resumed run pins the same versions.
  [[nodiscard]] std::vector<std::uint32_t> recent_versions() const {
    std::vector<std::uint32_t> out;
    for (std::uint32_t i = next_handled_ >= workers_ ? next_handled_ - workers_ : 0; i < next_handled_; ++i) {
      const auto it = version_after_.find(i);
      out.push_back(it == version_after_.end() ? announced_ : it->second);
    }
    return out;
  }

 private:
  std::uint32_t workers_;
  std::uint32_t next_new_;
  std::uint32_t next_handled_;
  std::uint32_t end_;
  std::uint32_t announced_ = 0;
  bool awaiting_verdict_ = false;
  std::set<std::uint32_t> flying_;
  std::set<std::uint32_t> again_;
  std::map<std::uint32_t, Result> results_;
  std::map<std::uint32_t, std::uint32_t> version_after_;  // episode index -> version after handling it
};

}  // namespace spikeservo::learner
