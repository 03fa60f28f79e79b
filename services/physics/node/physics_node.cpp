#include "physics_node.hpp"

#include "spikeservo/dds/endpoints.hpp"
#include "spikeservo/dds/node_runtime.hpp"
#include "spikeservo/dds/node_status_reporter.hpp"
#include "spikeservo/dds/topics.hpp"
#include "spikeservo/dds/wait_set.hpp"
#include "spikeservo/msgs/adapters.hpp"
#include "spikeservo/physics/lockstep_episode.hpp"
#include "spikeservo/physics/physics_sim.hpp"

#include <spdlog/spdlog.h>
#include <spikeservo/msg/CommandPubSubTypes.h>
#include <spikeservo/msg/EpisodeRequestPubSubTypes.h>
#include <spikeservo/msg/EpisodeStatusPubSubTypes.h>
#include <spikeservo/msg/FeaturesPubSubTypes.h>
#include <spikeservo/msg/SourceSelectPubSubTypes.h>
#include <spikeservo/msg/SourceSwitchPubSubTypes.h>
#include <spikeservo/msg/StatePubSubTypes.h>

#include <algorithm>
#include <chrono>
#include <deque>
#include <fmt/format.h>
#include <optional>

namespace spikeservo::physics {
namespace {

namespace wire = spikeservo::msg;
using Clock = std::chrono::steady_clock;
using namespace std::chrono_literals;

// The node drives lockstep episodes through the one LockstepEpisode stepper, as their port: its
// readers are where the samples come from, its deadline is how long a step waits.
class PhysicsNode final : private LockstepPort {
 public:
  PhysicsNode(dds::NodeRuntime& rt, const WorldConfig& world, const PhysicsConfig& cfg)
      : shutdown_(*rt.shutdown),
        cfg_(cfg),
        participant_(rt.participant),
        state_writer_(participant_, dds::topics::kState, rt.ns),
        status_writer_(participant_, dds::topics::kEpisodeStatus, rt.ns),
        switch_writer_(participant_, dds::topics::kSourceSwitch, rt.ns),
        command_reader_(participant_, dds::topics::kCommand, rt.ns, dds::qos::kLockstep),
        request_reader_(participant_, dds::topics::kEpisodeRequest, rt.ns, dds::qos::kRequest),
        select_reader_(participant_, dds::topics::kSourceSelect, rt.ns, dds::qos::kSelections),
        reporter_(participant_, rt.node),
        sim_(world, cfg) {
    for (const dds::EndpointInfo* e : std::initializer_list<const dds::EndpointInfo*>{
             &state_writer_, &status_writer_, &switch_writer_, &command_reader_, &request_reader_, &select_reader_}) {
      reporter_.track(*e);
    }
    // Idle, physics still drains its lockstep readers: they keep every unread sample (the
    // lockstep QoS role), so undrained they would fill and make their writers resend.
    idle_ws_.attach(request_reader_.data_condition())
        .attach(select_reader_.data_condition())
        .attach(command_reader_.data_condition())
        .attach(shutdown_.guard());
    step_ws_.attach(command_reader_.data_condition()).attach(shutdown_.guard());
    if (cfg_.mode == PhysicsMode::Lockstep && cfg_.lockstep.await_features) {
      features_reader_.emplace(participant_, dds::topics::kFeatures, rt.ns, dds::qos::kLockstep);
      reporter_.track(*features_reader_);
      step_ws_.attach(features_reader_->data_condition());
      idle_ws_.attach(features_reader_->data_condition());
    }
    pace_ws_.attach(shutdown_.guard());
  }

  void run() {
    reporter_.refuse_duplicate();  // one per kind and namespace
    reporter_.set_state(dds::NodeState::Idle);
    while (!shutdown_.requested()) {
      reporter_.publish_if_due();
      if (!pending_request_) {
        drain_selections();
        pending_request_ = take_request();
      }
      if (!pending_request_) {
        discard_commands();  // no episode runs: nothing can answer one
        discard_features();
        idle_ws_.wait(dds::NodeStatusReporter::kPeriod);
        continue;
      }
      const EpisodeRequest req = *pending_request_;
      pending_request_.reset();
      if (const auto why = sim_.check_request(req)) {
        reject(req, *why);
        continue;
      }
      run_episode(req);
    }
    reporter_.set_state(dds::NodeState::Stopping);
    reporter_.publish_now();
    spdlog::info("shutting down: {} episodes, {} steps", episodes_, total_steps_);
  }

 private:
  std::optional<EpisodeRequest> take_request() {
    wire::EpisodeRequest m;
    while (request_reader_.take(m)) {
      // A requester writes its request again until it sees STARTED (common/episode_progress.hpp):
      // a repeat of the running episode is that, never a new episode, and one of an episode that
      // already ran is a resend that came late or an id used twice: refused, with the reason.
      if (m.episode_id() != 0 && sim_.running() && m.episode_id() == sim_.request().episode_id) {
        spdlog::debug("ignoring a repeated request for the running episode {}", m.episode_id());
        continue;
      }
      if (m.episode_id() != 0 && std::find(started_ids_.begin(), started_ids_.end(), m.episode_id()) != started_ids_.end()) {
        EpisodeStatus again;
        again.episode_id = m.episode_id();
        again.seed = m.seed();
        again.event = EpisodeEvent::Finished;
        again.outcome = EpisodeOutcome::Rejected;
        again.reason = fmt::format("episode {} already ran on this physics; a new episode needs a new id", m.episode_id());
        spdlog::info("refusing a repeated request for episode {}, which already ran", m.episode_id());
        publish_status(again);
        continue;
      }
      if (auto r = msgs::from_msg(m)) return r;
      EpisodeRequest bad;
      bad.episode_id = m.episode_id();
      bad.seed = m.seed();
      reject(bad, fmt::format("unknown source value (source {} or an entry of source_schedule)", m.source()));
    }
    return std::nullopt;
  }

  void drain_selections() {
    wire::SourceSelect m;
    while (select_reader_.take(m)) {
      if (auto s = msgs::from_msg(m)) {
        sim_.submit_source_select(*s);
      } else {
        spdlog::warn("ignoring invalid SourceSelect (source {}, effective_step {})", m.source(), m.effective_step());
      }
    }
    publish_switches();  // between episodes a selection applies as it is submitted
  }

  // Where each applied selection took effect, for its requester (spikeservo select, the viewer).
  void publish_switches() {
    for (const SourceSwitch& sw : sim_.switches()) switch_writer_.write(msgs::to_msg(sw));
    sim_.clear_switches();
  }

  void publish_status(EpisodeStatus s) {
    status_writer_.write(msgs::to_msg(s));
  }

  void reject(const EpisodeRequest& req, const std::string& why) {
    spdlog::warn("rejecting episode {}: {}", req.episode_id, why);
    EpisodeStatus s;
    s.episode_id = req.episode_id;
    s.seed = req.seed;
    s.event = EpisodeEvent::Finished;
    s.outcome = EpisodeOutcome::Rejected;
    s.reason = why;
    publish_status(s);
  }

  void run_episode(const EpisodeRequest& req) {
    const auto t0 = Clock::now();
    episode_start_ = t0;
    sim_.start(req);
    if (started_ids_.size() >= kRememberedIds) started_ids_.pop_front();
    started_ids_.push_back(req.episode_id);
    ++episodes_;
    reporter_.set_state(dds::NodeState::Running);
    EpisodeStatus started;
    started.episode_id = req.episode_id;
    started.seed = req.seed;
    started.event = EpisodeEvent::Started;
    started.reason = "started";
    publish_status(started);
    spdlog::info("episode {} started: {} steps from [{:.3f}, {:.3f}, {:.3f}] m, source {}", req.episode_id,
                 req.num_steps, req.pose.p_W.x(), req.pose.p_W.y(), req.pose.p_W.z(), to_string(sim_.active_source()));
    physics_time_s_ = 0.0;
    if (cfg_.mode == PhysicsMode::Lockstep) {
      lockstep_loop();
    } else {
      realtime_loop();
    }
    total_steps_ += sim_.step();
    // The terminal State carries the final position and why the episode ended.
    msgs::to_msg(sim_.state(), state_msg_);
    state_writer_.write(state_msg_);
    EpisodeStatus done = sim_.finish_status();
    done.wall_time_s = std::chrono::duration<double>(Clock::now() - t0).count();
    done.physics_time_s = physics_time_s_;
    publish_status(done);
    spdlog::info("episode {} {}: {} ({} steps, {} missed deadlines, {} rejected, {:.0f} steps/s)", req.episode_id,
                 to_string(done.outcome), done.reason, done.steps_completed, done.missed_deadlines,
                 done.rejected_commands, done.steps_completed / std::max(done.wall_time_s, 1e-9));
    reporter_.set_state(dds::NodeState::Idle);
    reporter_.set_detail(fmt::format("episodes={} steps={} ignored_commands={}", episodes_, total_steps_, ignored_));
    reporter_.publish_now();
  }

  // Between steps: selections take effect, a new request preempts, shutdown aborts.
  bool boundary_checks() {
    if (shutdown_.requested()) {
      sim_.abort("shutdown requested");
      return false;
    }
    drain_selections();
    if (auto next = take_request()) {
      // An invalid request is refused without touching the running episode.
      if (const auto why = sim_.check_request(*next)) {
        reject(*next, *why);
        return true;
      }
      sim_.abort(fmt::format("preempted by episode {}", next->episode_id));
      pending_request_ = next;
      return false;
    }
    reporter_.set_progress(sim_.request().episode_id, sim_.step());
    reporter_.publish_if_due();
    return true;
  }

  void publish_step() {
    msgs::to_msg(sim_.begin_step(), state_msg_);
    state_writer_.write(state_msg_);
    if (!sim_.switches().empty()) publish_switches();
  }

  // Integrates one control period, timing it for EpisodeStatus.physics_time_s.
  template <class F>
  void integrate(F&& f) {
    before_integrate();
    f();
    after_integrate();
  }

  // --- LockstepPort ---------------------------------------------------------------------------
  bool at_boundary(PhysicsSim&) override {
    if (!boundary_checks()) return false;
    if (const double max_rate = cfg_.lockstep.max_steps_per_s; max_rate > 0.0) {
      pace_ws_.wait_until(episode_start_ + std::chrono::duration_cast<Clock::duration>(
                                               std::chrono::duration<double>(sim_.step() / max_rate)));
    }
    return true;
  }
  void publish(const VehicleState& state) override {
    msgs::to_msg(state, state_msg_);
    state_writer_.write(state_msg_);
    if (!sim_.switches().empty()) publish_switches();  // applied by begin_step() for this State
    step_deadline_ = Clock::now() + command_deadline_;
  }
  std::optional<VelocityCommand> take_command() override {
    wire::Command m;
    while (command_reader_.take(m)) {
      if (auto cmd = msgs::from_msg(m)) return cmd;
      ++ignored_;  // an unknown source value
    }
    return std::nullopt;
  }
  // With await_features: stale samples are dropped; with no camera matched there is nothing to wait for.
  bool features_arrived(std::uint32_t episode_id, std::uint32_t step) override {
    if (!features_reader_ || features_reader_->matched_count() == 0) return true;
    bool arrived = false;
    while (features_reader_->take(features_msg_)) {
      arrived |= features_msg_.episode_id() == episode_id && features_msg_.step() == step;
    }
    return arrived;
  }
  bool wait_for_samples() override { return step_ws_.wait_until(step_deadline_) || Clock::now() < step_deadline_; }
  [[nodiscard]] bool stop_requested() const override { return shutdown_.requested(); }
  void before_integrate() override { integrate_start_ = Clock::now(); }
  void after_integrate() override {
    physics_time_s_ += std::chrono::duration<double>(Clock::now() - integrate_start_).count();
  }
  // ---------------------------------------------------------------------------------------------

  enum class Answer { Accepted, Rejected, None };

  // Real time: the newest valid command for any step already published.
  Answer take_newest_command(VelocityCommand& out) {
    Answer answer = Answer::None;
    while (auto cmd = take_command()) {
      std::string why;
      switch (sim_.check(*cmd, &why, /*any_step=*/true)) {
        case CommandVerdict::Accept:
          out = *cmd;
          answer = Answer::Accepted;
          break;
        case CommandVerdict::Invalid:
          spdlog::warn("rejected command from {} for step {}: {}", to_string(cmd->source), cmd->step, why);
          sim_.note_rejected_command();
          break;
        default:
          ++ignored_;
      }
    }
    return answer;
  }

  // While idle: nothing can answer an episode that does not run.
  void discard_commands() {
    wire::Command m;
    while (command_reader_.take(m)) ++ignored_;
  }
  void discard_features() {
    if (!features_reader_) return;
    while (features_reader_->take(features_msg_)) {
    }
  }

  void lockstep_loop() {
    LockstepEpisode episode(sim_, features_reader_.has_value(), cfg_.lockstep.command_deadline_s);
    ignored_ += episode.run(*this).ignored_commands;
  }

  void realtime_loop() {
    const auto period = std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(cfg_.control_period_s));
    auto next_tick = Clock::now();
    std::optional<VelocityCommand> held;
    auto last_command = Clock::now();
    while (sim_.running()) {
      if (!boundary_checks()) return;
      publish_step();
      next_tick += period;
      while (Clock::now() < next_tick && !shutdown_.requested()) {
        step_ws_.wait_until(next_tick);
        VelocityCommand cmd;
        if (take_newest_command(cmd) == Answer::Accepted) {
          held = cmd;
          last_command = Clock::now();
        }
      }
      const double since = std::chrono::duration<double>(Clock::now() - last_command).count();
      const WatchdogStage stage = watchdog_stage(since, cfg_.realtime.level_after_s, cfg_.realtime.motors_off_after_s);
      integrate([&] {
        if (stage == WatchdogStage::Normal && held) {
          sim_.apply(*held);
        } else {
          sim_.apply_watchdog(
              stage == WatchdogStage::Normal ? WatchdogCause::AwaitingFirst : WatchdogCause::CommandTimeout, since);
        }
      });
      if (Clock::now() > next_tick + period) next_tick = Clock::now();  // overrun: do not try to catch up
    }
  }

  dds::ShutdownSignal& shutdown_;
  const PhysicsConfig& cfg_;
  dds::Participant participant_;
  dds::Writer<wire::StatePubSubType> state_writer_;
  dds::Writer<wire::EpisodeStatusPubSubType> status_writer_;
  dds::Writer<wire::SourceSwitchPubSubType> switch_writer_;
  dds::Reader<wire::CommandPubSubType> command_reader_;
  dds::Reader<wire::EpisodeRequestPubSubType> request_reader_;
  dds::Reader<wire::SourceSelectPubSubType> select_reader_;
  dds::NodeStatusReporter reporter_;
  dds::WaitSet idle_ws_;
  dds::WaitSet step_ws_;
  dds::WaitSet pace_ws_;
  PhysicsSim sim_;
  std::optional<dds::Reader<wire::FeaturesPubSubType>> features_reader_;  // lockstep.await_features only
  wire::State state_msg_;  // reused: no allocation per step
  wire::Features features_msg_;
  const Clock::duration command_deadline_ = std::chrono::duration_cast<Clock::duration>(
      std::chrono::duration<double>(cfg_.lockstep.command_deadline_s));
  Clock::time_point episode_start_{};
  Clock::time_point step_deadline_{};
  Clock::time_point integrate_start_{};
  double physics_time_s_ = 0.0;
  std::optional<EpisodeRequest> pending_request_;
  // The ids of the episodes started last (ids are unique per requester, episode_ids.hpp): a
  // repeat of one of their requests never flies again.
  static constexpr std::size_t kRememberedIds = 256;
  std::deque<std::uint32_t> started_ids_;
  std::uint64_t episodes_ = 0;
  std::uint64_t total_steps_ = 0;
  std::uint64_t ignored_ = 0;
};

}  // namespace

int run_physics_node(const ServiceOptions& options) {
  const auto world = options.load_world();
  const auto cfg = options.load_config<PhysicsConfig>();
  if (options.print_config_if_requested(cfg)) return 0;
  dds::NodeRuntime rt = dds::make_node_runtime(options);
  spdlog::info("mode {}, control period {:.3f} s, physics {:.0f} Hz, lockstep deadline {:.3f} s", to_string(cfg.mode),
               cfg.control_period_s, cfg.physics_rate_hz, cfg.lockstep.command_deadline_s);
  PhysicsNode node(rt, world, cfg);
  node.run();
  return 0;
}

}  // namespace spikeservo::physics
