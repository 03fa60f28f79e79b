#include "snn_learner_node.hpp"

#include "spikeservo/common/duration.hpp"
#include "spikeservo/common/episode_ids.hpp"
#include "spikeservo/dds/endpoints.hpp"
#include "spikeservo/dds/node_runtime.hpp"
#include "spikeservo/dds/node_status_reporter.hpp"
#include "spikeservo/dds/topics.hpp"
#include "spikeservo/dds/wait_set.hpp"
#include "spikeservo/msgs/adapters.hpp"
#include "spikeservo/snn_learner/progress_line.hpp"
#include "spikeservo/snn_learner/snn_learner.hpp"

#include <spdlog/spdlog.h>
#include <spikeservo/msg/CommandPubSubTypes.h>
#include <spikeservo/msg/EpisodeRequestPubSubTypes.h>
#include <spikeservo/msg/EpisodeStatusPubSubTypes.h>
#include <spikeservo/msg/FeaturesPubSubTypes.h>
#include <spikeservo/msg/SnnWeightsPubSubTypes.h>

#include <fmt/format.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <functional>
#include <stdexcept>
#include <vector>

namespace spikeservo::learner {
namespace {

namespace wire = spikeservo::msg;
using Clock = std::chrono::steady_clock;
using namespace std::chrono_literals;


class LearnerNode {
 public:
  LearnerNode(dds::NodeRuntime& rt, SnnLearner& learner)
      : shutdown_(*rt.shutdown),
        learner_(learner),
        participant_(rt.participant),
        features_reader_(participant_, dds::topics::kFeatures, rt.ns, dds::qos::kRecorder),
        command_reader_(participant_, dds::topics::kCommand, rt.ns, dds::qos::kRecorder),
        status_reader_(participant_, dds::topics::kEpisodeStatus, rt.ns, dds::qos::kEvents),
        request_writer_(participant_, dds::topics::kEpisodeRequest, rt.ns),
        weights_writer_(participant_, dds::topics::kSnnWeights),
        reporter_(participant_, rt.node),
        recorder_(learner.config().curriculum.end_steps),
        tty_(isatty(STDOUT_FILENO) == 1) {
    for (const dds::EndpointInfo* e : std::initializer_list<const dds::EndpointInfo*>{
             &features_reader_, &command_reader_, &status_reader_, &request_writer_, &weights_writer_}) {
      reporter_.track(*e);
    }
    ws_.attach(features_reader_.data_condition())
        .attach(command_reader_.data_condition())
        .attach(status_reader_.data_condition())
        .attach(shutdown_.guard());
  }

  int run() {
    reporter_.set_state(dds::NodeState::Starting);
    reporter_.refuse_duplicate();  // one learner per domain
    if (!connect()) return shutdown_.requested() ? 0 : 1;
    publish_weights(learner_.announce());
    const auto& cfg = learner_.config();
    const std::uint32_t first = learner_.episodes_handled();
    double steps_left = 0;
    for (std::uint32_t i = first; i < cfg.episodes; ++i) steps_left += curriculum_steps(cfg.curriculum, i, cfg.episodes);
    Progress progress{first, cfg.episodes, 0, steps_left, 0};
    const auto t0 = Clock::now();
    reporter_.set_state(dds::NodeState::Running);

    while (!learner_.done() && !shutdown_.requested()) {
      const EpisodePlan& plan = learner_.plan();
      const std::uint32_t steps = plan.num_steps;
      const std::uint32_t id = ids_.next();
      const std::optional<EpisodeStatus> status = fly(plan, id);
      if (shutdown_.requested()) break;
      const Verdict v = learner_.finish_attempt(status, recorder_, id);
      if (v == Verdict::Retry) continue;
      // The checkpoint goes first: if the learner dies between the two, the resumed run
      // re-announces the version the checkpoint names, and snn_inference withdraws any newer one.
      std::optional<SnnWeightsUpdate> weights;
      if (learner_.publish_due()) weights = learner_.publish();
      if (learner_.checkpoint_due()) learner_.checkpoint();
      if (weights) publish_weights(*weights);
      progress.done = learner_.episodes_handled();
      progress.steps_done += steps;
      progress.steps_left -= steps;
      progress.elapsed_s = std::chrono::duration<double>(Clock::now() - t0).count();
      show(progress);
    }
    if (tty_) std::fputc('\n', stdout);
    std::fflush(stdout);
    reporter_.set_state(dds::NodeState::Stopping);
    reporter_.publish_now();
    if (!learner_.done()) {
      spdlog::info("stopped at episode {} of {}; the last checkpoint is in {} (continue with --resume)",
                   learner_.episodes_handled(), cfg.episodes, learner_.checkpoint_dir().string());
      return 0;
    }
    spdlog::info("trained {} episodes ({} attempts dropped) in {:.1f} s; weights: {}", learner_.trainer().episodes(),
                 learner_.dropped_attempts(), progress.elapsed_s, (learner_.checkpoint_dir() / "latest.safetensors").string());
    return 0;
  }

 private:
  // Physics takes the requests, the camera and the expert supply the samples.
  bool connect() {
    const auto timeout = seconds_to_ms(learner_.config().connect_timeout_s);
    const auto deadline = Clock::now() + timeout;
    struct Need {
      const char* what;
      std::function<bool()> ok;
    };
    const Need needs[] = {{"physics (EpisodeRequest reader)", [&] { return request_writer_.matched_count() > 0; }},
                          {"physics (EpisodeStatus writer)", [&] { return status_reader_.matched_count() > 0; }},
                          {"the camera (Features writer)", [&] { return features_reader_.matched_count() > 0; }}};
    std::vector<Need> all(std::begin(needs), std::end(needs));
    // Every step needs the expert's command (the target), so its writer must be matched, not just
    // any Command writer: with snn_inference's matched first, the first request could go out
    // before the expert even knows this learner. Whose writer matched cannot be seen
    // (Fast DDS 2.9 has no get_matched_publication_data), so they are counted: with snn_inference
    // on the domain (its weights reader matched, as with DAgger, where it must be), one more.
    const bool dagger = learner_.config().dagger.beta > 0.0;
    all.push_back({"Command writer of the expert (with snn_inference there: a second one)", [&] {
                     return command_reader_.matched_count() >= (weights_writer_.matched_count() > 0 ? 2 : 1);
                   }});
    // With DAgger the SNN flies from the first planned episode on: snn_inference must have the
    // announced weights before that episode's request, so it has to be matched first.
    if (dagger) {
      all.push_back({"snn_inference (SnnWeights reader; needed for DAgger)",
                     [&] { return weights_writer_.matched_count() > 0; }});
    }
    const auto ready = [&] { return std::all_of(all.begin(), all.end(), [](const Need& n) { return n.ok(); }); };
    do {
      for (const Need& n : all) {
        while (!n.ok()) {
          if (shutdown_.requested()) return false;
          if (Clock::now() >= deadline) {
            spdlog::error("no {} on DDS domain {} within {:.0f} s: start physics, camera, expert (and snn_inference for "
                          "DAgger) first, e.g. with deploy/train.sh",
                          n.what, participant_.domain_id(), learner_.config().connect_timeout_s);
            return false;
          }
          reporter_.publish_if_due();
          ws_.wait(50ms);
          drain();
        }
      }
      dds::wait_for_settled_matches({&request_writer_, &status_reader_, &features_reader_, &command_reader_, &weights_writer_},
                                    dds::kMatchSettle, dds::kMatchSettleLimit, [&] {
                                      reporter_.publish_if_due();
                                      return !shutdown_.requested();
                                    });
    } while (!shutdown_.requested() && !ready());  // a peer that went during the settle is waited for again
    return !shutdown_.requested();
  }

  // Requests one attempt and collects its samples until physics reports the end and every step
  // is in (or the grace period runs out). nullopt: no FINISHED arrived.
  std::optional<EpisodeStatus> fly(const EpisodePlan& plan, std::uint32_t id) {
    drain();  // leftovers of an earlier attempt must not count for this one
    recorder_.begin(id, plan.num_steps);
    current_id_ = id;
    finished_.reset();
    started_ = false;
    if (request_writer_.matched_count() == 0) {
      throw std::runtime_error("physics is gone (no EpisodeRequest reader matched); the last checkpoint is in " +
                               learner_.checkpoint_dir().string() + " (continue with --resume)");
    }
    if (!request_writer_.write(msgs::to_msg(plan.request(id))) || !request_writer_.wait_for_acknowledgments(5s)) {
      spdlog::warn("episode {}: physics did not acknowledge the request", id);
    }
    reporter_.set_progress(id, 0);
    // Physics that does not even start the episode is not a bad episode but a broken set: stop,
    // rather than skip every remaining plan one timeout at a time.
    const auto start_deadline = Clock::now() + kStartTimeout;
    while (!started_ && !finished_ && !shutdown_.requested() && Clock::now() < start_deadline) {
      ws_.wait_until(std::min(start_deadline, Clock::now() + dds::NodeStatusReporter::kPeriod));
      drain();
      reporter_.publish_if_due();
    }
    if (shutdown_.requested()) return std::nullopt;
    if (!started_ && !finished_) {
      throw std::runtime_error(fmt::format("physics did not start episode {} within {} s; the last checkpoint is in {} "
                                           "(continue with --resume)",
                                           id, kStartTimeout.count(), learner_.checkpoint_dir().string()));
    }
    const double timeout_s = learner_.config().episode_timeout_s > 0 ? learner_.config().episode_timeout_s
                                                                     : 10.0 + 0.5 * plan.num_steps;
    const auto deadline = Clock::now() + seconds_to_ms(timeout_s);
    while (!finished_ && !shutdown_.requested() && Clock::now() < deadline) {
      ws_.wait_until(std::min(deadline, Clock::now() + dds::NodeStatusReporter::kPeriod));
      drain();
      reporter_.publish_if_due();
    }
    if (!finished_) return std::nullopt;
    const auto grace = Clock::now() + seconds_to_ms(learner_.config().sample_grace_s);
    while (!recorder_.complete(finished_->steps_completed) && !shutdown_.requested() && Clock::now() < grace) {
      ws_.wait_until(grace);
      drain();
    }
    return finished_;
  }

  void drain() {
    while (features_reader_.take(features_msg_)) recorder_.add_features(msgs::from_msg(features_msg_));
    while (command_reader_.take(command_msg_)) {
      if (const auto c = msgs::from_msg(command_msg_)) recorder_.add_command(*c);
    }
    wire::EpisodeStatus m;
    while (status_reader_.take(m)) {
      const auto s = msgs::from_msg(m);
      if (s && s->episode_id == current_id_ && s->event == EpisodeEvent::Started) started_ = true;
      if (s && s->episode_id == current_id_ && s->event == EpisodeEvent::Finished) finished_ = s;
    }
  }

  // Latched, and acknowledged before the next request: snn_inference has it before that episode.
  void publish_weights(const SnnWeightsUpdate& w) {
    if (!weights_writer_.write(msgs::to_msg(w)) || !weights_writer_.wait_for_acknowledgments(10s)) {
      spdlog::warn("SnnWeights version {} was not acknowledged by every reader", w.version);
    }
    spdlog::info("published SnnWeights version {} ({} bytes, {} episodes trained)", w.version, w.blob.size(),
                 w.episodes_trained);
  }

  void show(const Progress& p) {
    const EpisodeRecord& r = learner_.last_record();
    const std::string extra =
        r.trained ? fmt::format("loss {:.4f}  rate {:.3f}  err {:.2f} m", r.loss.total, r.loss.rbar, r.final_error_m)
                  : std::string("episode skipped");
    reporter_.set_progress(r.episode_id, r.steps_completed);
    reporter_.set_detail(fmt::format("episode {}/{} ETA {} {}", p.done, p.total, format_eta(p), extra));
    reporter_.publish_if_due();
    const auto now = Clock::now();
    if (tty_) {
      if (now - last_shown_ < 250ms && p.done < p.total) return;
      std::fprintf(stdout, "\r%s\033[K", format_progress(p, extra, 120).c_str());
    } else {
      const std::uint32_t every = std::max<std::uint32_t>(1, p.total / 20);
      if (p.done % every != 0 && p.done < p.total) return;
      std::fprintf(stdout, "%s\n", format_progress(p, extra, 120).c_str());
    }
    std::fflush(stdout);
    last_shown_ = now;
  }

  dds::ShutdownSignal& shutdown_;
  SnnLearner& learner_;
  dds::Participant participant_;
  dds::Reader<wire::FeaturesPubSubType> features_reader_;
  dds::Reader<wire::CommandPubSubType> command_reader_;
  dds::Reader<wire::EpisodeStatusPubSubType> status_reader_;
  dds::Writer<wire::EpisodeRequestPubSubType> request_writer_;
  dds::Writer<wire::SnnWeightsPubSubType> weights_writer_;
  dds::NodeStatusReporter reporter_;
  dds::WaitSet ws_;
  EpisodeRecorder recorder_;
  wire::Features features_msg_;
  wire::Command command_msg_;
  static constexpr std::chrono::seconds kStartTimeout{20};
  std::optional<EpisodeStatus> finished_;
  bool started_ = false;
  std::uint32_t current_id_ = 0;
  EpisodeIds ids_;  // unique to this process: a restarted learner never reuses an id physics has seen
  bool tty_ = false;
  Clock::time_point last_shown_{};
};

}  // namespace

int run_learner_node(const ServiceOptions& base, const LearnerRunOptions& run) {
  ServiceOptions options = base;
  if (run.episodes) options.overrides.push_back(fmt::format("episodes={}", *run.episodes));
  if (run.dagger_beta) options.overrides.push_back(fmt::format("dagger.beta={}", *run.dagger_beta));
  if (!run.run_dir.empty()) options.overrides.push_back("run_dir=" + run.run_dir);
  const auto world = options.load_world();
  const auto cfg = options.load_config<LearnerConfig>();
  if (options.print_config_if_requested(cfg)) return 0;
  dds::NodeRuntime rt = dds::make_node_runtime(options);  // logging first: resume() reports what it found
  SnnLearner learner(cfg, world.task);
  if (run.resume) {
    learner.resume();
  } else {
    learner.start_fresh();
  }
  spdlog::info("training {} episodes (curriculum {} -> {} steps, DAgger beta {} per {}), seed {}, run dir {}",
               cfg.episodes, cfg.curriculum.start_steps, cfg.curriculum.end_steps, cfg.dagger.beta,
               to_string(cfg.dagger.mode), cfg.seed, learner.run_dir().string());
  LearnerNode node(rt, learner);
  return node.run();
}

}  // namespace spikeservo::learner
