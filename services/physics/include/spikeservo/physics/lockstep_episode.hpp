#pragma once
// The lockstep protocol's rules for one episode (docs/architecture.md, "The lockstep protocol"),
// in one place. The physics node and the in-process harness both run an episode through it, each
// with its own LockstepPort (where samples come from, and how long to wait for them):
//
//   for each step k:   port.at_boundary()            selections, a pre-empting request, pacing
//                      port.publish(State(k))
//                      take commands until one answers step k from the active source (Accept:
//                      applied; Invalid: rejected, the watchdog flies the step at once), ignoring
//                      stale, early and other sources' commands; with await_features, also until
//                      Features(k) arrived; both within the port's deadline
//                      integrate: the command, or the watchdog (deadline missed, since_command_s
//                      growing by one control period per step without a command)

#include "spikeservo/common/types.hpp"
#include "spikeservo/physics/physics_sim.hpp"

#include <cstdint>
#include <optional>

namespace spikeservo::physics {

class LockstepPort {
 public:
  virtual ~LockstepPort() = default;
  // Before State(k): submit selections, pace. False ends the episode; the port has then called
  // sim.abort() with the reason (a pre-empting request, shutdown).
  virtual bool at_boundary(PhysicsSim& sim) = 0;
  // Publishes State(k). The wait for its answers starts here.
  virtual void publish(const VehicleState& state) = 0;
  // The next Command sample that arrived, without waiting; nullopt when none is there now.
  // Samples that cannot be decoded are the port's to count and drop.
  virtual std::optional<VelocityCommand> take_command() = 0;
  // Drains the Features that arrived and says whether Features(step) of `episode_id` is among
  // them (or arrived earlier in this step's wait). True when no camera is there to wait for.
  virtual bool features_arrived(std::uint32_t episode_id, std::uint32_t step) = 0;
  // Waits for more samples; false once the step's deadline has passed (in-process: at once,
  // since every source has answered when publish() returned).
  virtual bool wait_for_samples() = 0;
  // Shutdown: the episode is aborted unless the step already has its answer.
  [[nodiscard]] virtual bool stop_requested() const = 0;
  // Around each integration (the node times them for EpisodeStatus.physics_time_s).
  virtual void before_integrate() {}
  virtual void after_integrate() {}
};

// What one episode's lockstep did besides what PhysicsSim counts.
struct LockstepCounters {
  std::uint64_t ignored_commands = 0;  // stale, early or another source's: not for the open step
  std::uint32_t late_features = 0;     // steps flown without the camera's Features (await_features)
};

class LockstepEpisode {
 public:
  // `await_features`: also wait for Features(k) (lockstep.await_features); `deadline_s` is only
  // for the log lines (the port owns the wait).
  LockstepEpisode(PhysicsSim& sim, bool await_features, double deadline_s);

  // Runs the episode started with sim.start() until it ends (or the port ends it).
  LockstepCounters run(LockstepPort& port);

  // The same loop one step at a time, for a driver that answers between the two halves (the
  // Python environment: the caller sees State(k), then sends its command): open_step() runs the
  // boundary and publishes State(k) (false: the episode is over, nothing published);
  // close_step() takes the answers and integrates step k (false: the port ended the episode).
  // run() is `begin(); while (open_step(port) && close_step(port)) {}`.
  void begin();
  bool open_step(LockstepPort& port);
  bool close_step(LockstepPort& port);
  [[nodiscard]] const LockstepCounters& counters() const { return counters_; }

 private:
  enum class Answer : std::uint8_t { None, Accepted, Rejected };
  // Consumes the commands there are; decides on the first that answers the open step.
  Answer take_answer(LockstepPort& port, VelocityCommand& out);
  void log_rejection(const VelocityCommand& c, const std::string& why);

  PhysicsSim& sim_;
  bool await_features_;
  double deadline_s_;
  LockstepCounters counters_;
  std::uint64_t rejected_logged_ = 0;
  std::uint64_t missed_logged_ = 0;
  double since_command_s_ = 0.0;
};

}  // namespace spikeservo::physics
