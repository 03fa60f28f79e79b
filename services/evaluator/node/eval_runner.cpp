#include "eval_runner.hpp"

#include "camera_image_frame.hpp"

#include "spikeservo/common/duration.hpp"
#include "spikeservo/common/episode_ids.hpp"
#include "spikeservo/common/initial_pose.hpp"
#include "spikeservo/common/rng.hpp"
#include "spikeservo/dds/endpoints.hpp"
#include "spikeservo/dds/topics.hpp"
#include "spikeservo/dds/wait_set.hpp"
#include "spikeservo/evaluator/eval_metrics.hpp"
#include "spikeservo/msgs/adapters.hpp"
#include "spikeservo/snn/safetensors.hpp"
#include "spikeservo/snn/snn_checkpoint.hpp"
#include "spikeservo/snn/snn_weights_packet.hpp"

#include <spdlog/spdlog.h>
#include <opencv2/imgcodecs.hpp>
#include <spikeservo/msg/CameraImagePubSubTypes.h>
#include <spikeservo/msg/CommandPubSubTypes.h>
#include <spikeservo/msg/EpisodeRequestPubSubTypes.h>
#include <spikeservo/msg/EpisodeStatusPubSubTypes.h>
#include <spikeservo/msg/FeaturesPubSubTypes.h>
#include <spikeservo/msg/SnnTelemetryPubSubTypes.h>
#include <spikeservo/msg/SnnWeightsPubSubTypes.h>
#include <spikeservo/msg/StatePubSubTypes.h>

#include <fmt/format.h>
#include <unistd.h>

#include <chrono>
#include <fstream>
#include <iostream>
#include <regex>
#include <stdexcept>

namespace spikeservo::evaluator {
namespace {

namespace wire = spikeservo::msg;
using Clock = std::chrono::steady_clock;
using namespace std::chrono_literals;

// Stream tag of evaluation poses (common/initial_pose.hpp lists the others).
constexpr std::uint64_t kSeedStreamEvaluation = 201;


class Runner {
 public:
  Runner(dds::NodeRuntime& rt, const EvaluateOptions& o, const TaskConfig& task)
      : rt_(rt),
        o_(o),
        task_(task),
        participant_(rt.participant),
        requests_(participant_, dds::topics::kEpisodeRequest, rt_.ns),
        weights_(participant_, dds::topics::kSnnWeights),
        states_(participant_, dds::topics::kState, rt_.ns, dds::qos::kRecorder),
        features_(participant_, dds::topics::kFeatures, rt_.ns, dds::qos::kRecorder),
        commands_(participant_, dds::topics::kCommand, rt_.ns, dds::qos::kRecorder),
        telemetry_(participant_, dds::topics::kSnnTelemetry, rt_.ns, dds::qos::kRecorder),
        status_(participant_, dds::topics::kEpisodeStatus, rt_.ns, dds::qos::kEvents),
        images_(participant_, dds::topics::kCameraImage, rt_.ns, dds::qos::kLatched) {
    ws_.attach(states_.data_condition())
        .attach(features_.data_condition())
        .attach(commands_.data_condition())
        .attach(telemetry_.data_condition())
        .attach(status_.data_condition())
        .attach(images_.data_condition())
        .attach(rt.shutdown->guard());
  }

  // Everyone the runs need; the message names the first missing one.
  std::optional<std::string> connect() {
    const auto t = seconds_to_ms(o_.connect_timeout_s);
    if (!requests_.wait_for_matched(1, t) || !status_.wait_for_matched(1, t)) return "physics";
    if (!features_.wait_for_matched(1, t)) return "the camera";
    if (!weights_.wait_for_matched(1, t) || !telemetry_.wait_for_matched(1, t)) return "snn_inference";
    if (!commands_.wait_for_matched(2, t)) return "the expert";  // expert + snn_inference
    if (!states_.wait_for_matched(1, t)) return "physics (State)";
    dds::wait_for_settled_matches({&requests_, &status_, &features_, &weights_, &telemetry_, &commands_, &states_, &images_},
                                  dds::kMatchSettle, dds::kMatchSettleLimit, [&] { return !rt_.shutdown->requested(); });
    return std::nullopt;
  }

  bool publish(const SnnWeightsUpdate& w) {
    weights_.write(msgs::to_msg(w));
    return weights_.wait_for_acknowledgments(10s);
  }

  // One run; nullopt (logged) when it could not be recorded completely.
  std::optional<EvalRun> fly(std::uint32_t pose_index, std::uint64_t seed, const InitialPose& pose, CommandSource c,
                             std::uint32_t expected_version) {
    drain();
    EvalRun run;
    run.pose_index = pose_index;
    run.seed = seed;
    run.controller = c;
    run.p0_W = pose.p_W;
    run.steps.assign(o_.steps, EvalStep{});
    for (std::uint32_t k = 0; k < o_.steps; ++k) run.steps[k].step = k;
    have_state_.assign(o_.steps, 0);
    run_ = &run;
    frames_.clear();
    id_ = ids_.next();
    finished_.reset();
    EpisodeRequest r = seeded_request(id_, seed, o_.steps, task_, c);
    r.pose = pose;  // the caller's, drawn from the same seed
    requests_.write(msgs::to_msg(r));
    if (!requests_.wait_for_acknowledgments(10s)) spdlog::warn("episode {}: physics did not acknowledge", id_);
    const auto deadline = Clock::now() + 30s + std::chrono::milliseconds(100) * o_.steps;
    while (!finished_ && !rt_.shutdown->requested() && Clock::now() < deadline) {
      ws_.wait_until(std::min(deadline, Clock::now() + 250ms));
      drain();
    }
    if (!finished_) {
      spdlog::error("episode {} ({} from pose {}): no EpisodeStatus(FINISHED) in time", id_, to_string(c), pose_index);
      return std::nullopt;
    }
    if (finished_->outcome == EpisodeOutcome::Rejected) {
      throw std::runtime_error(fmt::format("physics rejected episode {} ({} from pose {}): {}", id_, to_string(c),
                                           pose_index, finished_->reason));
    }
    run.status = *finished_;
    const std::uint32_t n = finished_->steps_completed;
    const auto grace = Clock::now() + seconds_to_ms(o_.sample_grace_s);
    while (!complete(run, n) && Clock::now() < grace && !rt_.shutdown->requested()) {
      ws_.wait_until(grace);
      drain();
    }
    run_ = nullptr;
    save_frames(run);
    run.steps.resize(n);
    if (!complete(run, n)) {
      spdlog::error("episode {} ({} from pose {}): samples missing after {:.1f} s", id_, to_string(c), pose_index,
                    o_.sample_grace_s);
      return std::nullopt;
    }
    if (c == CommandSource::Snn) {
      for (const auto& s : run.steps) {
        if (s.weights_version != expected_version) {
          throw std::runtime_error(fmt::format("snn_inference flew weights version {} at step {}, not the evaluated {}",
                                               s.weights_version, s.step, expected_version));
        }
      }
    }
    return run;
  }

 private:
  // Both controllers answer every step whichever flies (the other in the shadow), so a run is
  // complete only with both: otherwise a shadow answer still in flight at the end would make the
  // recorded run depend on timing.
  bool complete(const EvalRun& run, std::uint32_t n) const {
    for (std::uint32_t k = 0; k < n; ++k) {
      const EvalStep& s = run.steps[k];
      if (!have_state_[k] || !s.o || !s.expert_v_W || !s.snn_v_W || !s.rate) return false;
    }
    return true;
  }

  // Written after the run: encoding PNGs while it flies would delay reading the lockstep topics.
  void save_frames(const EvalRun& run) {
    if (frames_.empty()) return;
    const auto dir = o_.out / "frames";
    std::filesystem::create_directories(dir);
    for (const auto& [step, image] : frames_) {
      const auto path = dir / fmt::format("pose{:03d}_{}_step{:04d}.png", run.pose_index, to_string(run.controller), step);
      if (!cv::imwrite(path.string(), image)) spdlog::warn("cannot write {}", path.string());
    }
    frames_.clear();
  }

  // Frames spread over the run: the j-th kept frame is the first at or after step j * steps / N.
  void keep_frame() {
    if (run_ == nullptr || image_msg_.episode_id() != id_ || run_->pose_index != 0 ||
        frames_.size() >= o_.frames_per_run) {
      return;
    }
    const auto wanted = static_cast<std::uint32_t>(static_cast<std::uint64_t>(frames_.size()) * o_.steps / o_.frames_per_run);
    if (image_msg_.step() < wanted || (!frames_.empty() && image_msg_.step() <= frames_.back().first)) return;
    try {
      frames_.emplace_back(image_msg_.step(), annotated_camera_image(image_msg_));
    } catch (const std::exception& e) {
      spdlog::warn("episode {}: {}", id_, e.what());
    }
  }

  EvalStep* at(std::uint32_t episode, std::uint32_t step) {
    if (run_ == nullptr || episode != id_ || step >= run_->steps.size()) return nullptr;
    return &run_->steps[step];
  }

  void drain() {
    while (states_.take(state_msg_)) {
      const auto s = msgs::from_msg(state_msg_);
      if (!s || s->terminal) continue;
      if (EvalStep* e = at(s->episode_id, s->step)) {
        e->t_s = s->sim_time_s;
        e->p_W = s->body.p_W;
        e->v_W = s->body.v_W;
        e->active = s->active_source;
        e->watchdog = s->watchdog_active;
        have_state_[s->step] = 1;
      }
    }
    while (features_.take(features_msg_)) {
      const FeatureVector f = msgs::from_msg(features_msg_);
      if (EvalStep* e = at(f.episode_id, f.step)) {
        e->o = f.o;
        e->visible = f.visible;
      }
    }
    while (commands_.take(command_msg_)) {
      const auto c = msgs::from_msg(command_msg_);
      if (!c) continue;
      if (EvalStep* e = at(c->episode_id, c->step)) {
        if (c->source == CommandSource::Expert) e->expert_v_W = c->v_W;
        if (c->source == CommandSource::Snn) e->snn_v_W = c->v_W;
      }
    }
    while (telemetry_.take(telemetry_msg_)) {
      const SnnTelemetrySample t = msgs::from_msg(telemetry_msg_);
      if (EvalStep* e = at(t.episode_id, t.step)) {
        e->rate = t.mean_rate;
        e->spikes = t.spike_count;
        e->weights_version = t.weights_version;
      }
    }
    while (images_.take(image_msg_)) keep_frame();
    wire::EpisodeStatus m;
    while (status_.take(m)) {
      const auto s = msgs::from_msg(m);
      if (s && s->episode_id == id_ && s->event == EpisodeEvent::Finished) finished_ = s;
    }
  }

  dds::NodeRuntime& rt_;
  const EvaluateOptions& o_;
  TaskConfig task_;
  dds::Participant participant_;
  dds::Writer<wire::EpisodeRequestPubSubType> requests_;
  dds::Writer<wire::SnnWeightsPubSubType> weights_;
  dds::Reader<wire::StatePubSubType> states_;
  dds::Reader<wire::FeaturesPubSubType> features_;
  dds::Reader<wire::CommandPubSubType> commands_;
  dds::Reader<wire::SnnTelemetryPubSubType> telemetry_;
  dds::Reader<wire::EpisodeStatusPubSubType> status_;
  dds::Reader<wire::CameraImagePubSubType> images_;
  dds::WaitSet ws_;
  wire::State state_msg_;
  wire::Features features_msg_;
  wire::Command command_msg_;
  wire::SnnTelemetry telemetry_msg_;
  wire::CameraImage image_msg_;
  std::vector<std::pair<std::uint32_t, cv::Mat>> frames_;  // (step, annotated frame) of the current run
  EvalRun* run_ = nullptr;
  std::vector<std::uint8_t> have_state_;
  std::optional<EpisodeStatus> finished_;
  std::uint32_t id_ = 0;
  EpisodeIds ids_;
};

void write_csv(const std::filesystem::path& path, const EvalRun& r) {
  std::ofstream f(path);
  f << "step,t_s,px,py,pz,vx,vy,vz,active,watchdog,expert_vx,expert_vy,expert_vz,snn_vx,snn_vy,snn_vz,q,dx,dy,s,gx,gy,"
       "visible,rate,spikes\n";
  const auto vec = [&](const std::optional<Eigen::Vector3d>& v) {
    return v ? fmt::format("{},{},{}", v->x(), v->y(), v->z()) : std::string(",,");
  };
  for (const auto& s : r.steps) {
    f << fmt::format("{},{},{},{},{},{},{},{},{},{},{},{},", s.step, s.t_s, s.p_W.x(), s.p_W.y(), s.p_W.z(), s.v_W.x(),
                     s.v_W.y(), s.v_W.z(), to_string(s.active), s.watchdog ? 1 : 0, vec(s.expert_v_W), vec(s.snn_v_W));
    if (s.o) {
      f << fmt::format("{},{},{},{},{},{},", (*s.o)[0], (*s.o)[1], (*s.o)[2], (*s.o)[3], (*s.o)[4], (*s.o)[5]);
    } else {
      f << ",,,,,,";
    }
    f << (s.visible ? 1 : 0) << "," << (s.rate ? fmt::format("{}", *s.rate) : "") << "," << s.spikes << "\n";
  }
}

}  // namespace

namespace {

// What an earlier evaluation (and `spikeservo report`) wrote into `out`, and nothing else: a
// summary or report left beside runs that stop half-way would describe other runs, while a
// directory the user keeps other files in must not be emptied.
void remove_earlier_results(const std::filesystem::path& out) {
  static const std::regex run_csv(R"(pose\d{3}_(expert|snn)\.csv)"), frame_png(R"(pose\d{3}_(expert|snn)_step\d{4}\.png)"),
      figure_png(R"((fig\d_[a-z_]+|training_curves)\.png)");
  const auto remove_matching = [](const std::filesystem::path& dir, const std::regex& name) {
    std::error_code ec;
    if (!std::filesystem::is_directory(dir, ec)) return;
    for (const auto& e : std::filesystem::directory_iterator(dir)) {
      if (e.is_regular_file() && std::regex_match(e.path().filename().string(), name)) std::filesystem::remove(e.path());
    }
  };
  remove_matching(out / "runs", run_csv);
  remove_matching(out / "frames", frame_png);
  remove_matching(out / "figures", figure_png);
  for (const char* file : {"summary.json", "summary.md", "report.html"}) std::filesystem::remove(out / file);
}

}  // namespace

int run_evaluation(const EvaluateOptions& o, const WorldConfig& world, const snn::SnnModelConfig& model,
                   dds::NodeRuntime& rt) {
  std::vector<std::uint8_t> blob;
  try {
    blob = snn::read_file_bytes(o.weights);
    (void)snn::decode_weights(blob, o.weights.string(), &model);
  } catch (const std::exception& e) {
    throw config::ConfigError(fmt::format("--weights: {}", e.what()));
  }
  // A version derived from the content: evaluating the same file twice is a duplicate, not a swap.
  const std::uint32_t crc = snn::crc32_of(blob);
  const std::uint32_t version = 0x40000000U | (crc & 0x3FFFFFFFU);
  const SnnWeightsUpdate packet = snn::make_weights_packet(std::move(blob), version, 0, "evaluate " + o.weights.filename().string());

  Runner runner(rt, o, world.task);
  if (const auto missing = runner.connect()) {
    std::fprintf(stderr, "spikeservo: no %s on DDS domain %d within %.0f s (start them with deploy/up.sh fly-snn "
                         "--weights W)\n",
                 missing->c_str(), rt.participant.domain_id, o.connect_timeout_s);
    return 3;
  }
  if (!runner.publish(packet)) {
    std::fprintf(stderr, "spikeservo: snn_inference did not acknowledge the weights\n");
    return 3;
  }
  if (rt.shutdown->requested()) return 3;
  remove_earlier_results(o.out);
  std::filesystem::create_directories(o.out / "runs");
  EvalConfig cfg;
  cfg.network.proj_hidden = model.proj_hidden;
  cfg.network.neurons = model.neurons;
  cfg.network.internal_steps = model.internal_steps;
  cfg.network.leaky_stages = model.output_decay > 0.0 ? model.output_stages : 0;
  std::vector<EvalRun> runs;
  std::vector<RunMetrics> metrics;
  for (std::uint32_t i = 0; i < o.poses && !rt.shutdown->requested(); ++i) {
    const std::uint64_t seed = derive_seed(o.seed, kSeedStreamEvaluation + static_cast<std::uint64_t>(i) * 1000);
    const InitialPose pose = sample_initial_pose(seed, world.task);
    std::string line = fmt::format("pose {}/{} from [{:.2f}, {:.2f}, {:.2f}] m:", i + 1, o.poses, pose.p_W.x(),
                                   pose.p_W.y(), pose.p_W.z());
    for (CommandSource c : {CommandSource::Expert, CommandSource::Snn}) {
      auto run = runner.fly(i, seed, pose, c, version);
      if (!run) {
        const std::string recorded = runs.empty() ? std::string("no run was recorded")
                                                  : fmt::format("the {} runs recorded are in {}", runs.size(),
                                                                (o.out / "runs").string());
        if (rt.shutdown->requested()) {
          std::fprintf(stderr, "spikeservo: evaluation interrupted at pose %u of %u; %s and no summary was written\n", i + 1,
                       o.poses, recorded.c_str());
        } else {
          std::fprintf(stderr,
                       "spikeservo: evaluation stopped at pose %u of %u (the %s run could not be recorded, see above); "
                       "%s and no summary was written. Check the services (spikeservo status) and run the evaluation "
                       "again: its runs are deterministic\n",
                       i + 1, o.poses, std::string(to_string(c)).c_str(), recorded.c_str());
        }
        return 3;
      }
      const RunMetrics m = compute_metrics(*run, world.task.target_W, cfg);
      line += fmt::format("  {} {} {:.1f} cm", to_string(c), m.outcome, 100 * m.final_error_m);
      write_csv(o.out / "runs" / fmt::format("pose{:03d}_{}.csv", i, to_string(c)), *run);
      runs.push_back(std::move(*run));
      metrics.push_back(m);
    }
    std::fprintf(stderr, "%s\n", line.c_str());
  }
  if (rt.shutdown->requested()) return 3;
  nlohmann::json summary = summary_json(runs, metrics, cfg);
  summary["weights"] = o.weights.string();
  summary["weights_version"] = version;
  summary["seed"] = o.seed;
  summary["steps"] = o.steps;
  summary["target"] = {world.task.target_W.x(), world.task.target_W.y(), world.task.target_W.z()};
  const std::string md = summary_markdown(summary);
  const std::string json_text = summary.dump(2) + "\n";
  snn::write_file_atomic(o.out / "summary.json", {reinterpret_cast<const std::uint8_t*>(json_text.data()), json_text.size()});
  const std::string md_text = fmt::format("# Evaluation: {} poses x {} steps, seed {}\n\nweights: `{}`\n\n{}", o.poses,
                                          o.steps, o.seed, o.weights.string(), md);
  snn::write_file_atomic(o.out / "summary.md", {reinterpret_cast<const std::uint8_t*>(md_text.data()), md_text.size()});
  std::cout << md << std::flush;
  return 0;
}

}  // namespace spikeservo::evaluator
