#include "spikeservo/harness/in_process_harness.hpp"

#include "spikeservo/harness/closed_loop_configs.hpp"

#include <fmt/format.h>

#include <stdexcept>
#include <vector>

namespace spikeservo::harness {

// The stepper's port in process: publishing State(k) computes every source's answer at once, in
// the order the services would (expert, camera -> SNN, other providers); there is nothing to wait
// for afterwards.
class InProcessPort final : public physics::LockstepPort {
 public:
  InProcessPort(expert::PidExpert& expert, camera::CameraPipeline* camera, snn_inference::SnnInference* snn,
                const std::map<CommandSource, CommandScript>& providers, const FrameHook& frame_hook,
                EpisodeRecord& rec, bool record)
      : expert_(expert), camera_(camera), snn_(snn), providers_(providers), frame_hook_(frame_hook), rec_(rec),
        record_(record) {
    answers_.reserve(2 + providers.size());
  }

  bool at_boundary(physics::PhysicsSim&) override { return true; }
  [[nodiscard]] bool recording() const { return record_; }

  void publish(const VehicleState& state) override {
    answers_.clear();
    next_ = 0;
    open_.state = state;
    open_.expert = expert_.command(state);
    answers_.push_back(open_.expert);
    if (record_) {
      rec_.states.push_back(state);
      rec_.expert.push_back(open_.expert);
    }
    if (camera_ != nullptr) {
      const FeatureVector& f = camera_->process(state);
      open_.features = f;
      if (frame_hook_) frame_hook_(f, *camera_);
      if (record_) rec_.features.push_back(f);
      if (snn_ != nullptr) {
        open_.snn = snn_->step(f);
        if (open_.snn) answers_.push_back(open_.snn->command);
        if (record_) rec_.snn.push_back(open_.snn);
      }
    }
    for (const auto& [source, provider] : providers_) {
      for (const VelocityCommand& c : provider(state)) answers_.push_back(c);
    }
  }

  // A late answer to the open step, after its State was seen.
  void answer(const VelocityCommand& c) { answers_.push_back(c); }
  [[nodiscard]] const OpenStep& open() const { return open_; }

  std::optional<VelocityCommand> take_command() override {
    if (next_ >= answers_.size()) return std::nullopt;
    return answers_[next_++];
  }
  bool features_arrived(std::uint32_t, std::uint32_t) override { return true; }
  bool wait_for_samples() override { return false; }
  [[nodiscard]] bool stop_requested() const override { return false; }

 private:
  expert::PidExpert& expert_;
  camera::CameraPipeline* camera_;
  snn_inference::SnnInference* snn_;
  const std::map<CommandSource, CommandScript>& providers_;
  const FrameHook& frame_hook_;
  EpisodeRecord& rec_;
  bool record_;
  std::vector<VelocityCommand> answers_;
  std::size_t next_ = 0;
  OpenStep open_;
};

InProcessHarness::InProcessHarness(const WorldConfig& world, const physics::PhysicsConfig& physics,
                                   const expert::ExpertConfig& expert)
    : world_(world), sim_(world, physics), expert_(expert, world.task.target_W) {}

void InProcessHarness::add_camera(const camera::CameraConfig& config) {
  camera_.reset();
  camera_config_ = config;  // the pipeline keeps a reference
  camera_.emplace(world_, *camera_config_);
}

snn_inference::SnnInference& InProcessHarness::add_snn(const snn_inference::SnnInferenceConfig& config) {
  if (!camera_) throw std::logic_error("InProcessHarness::add_snn: the SNN flies from Features; add the camera first");
  snn_.emplace(config);
  return *snn_;
}

void InProcessHarness::set_provider(CommandSource source, CommandProvider provider) {
  set_script(source, [p = std::move(provider)](const VehicleState& s) { return std::vector<VelocityCommand>{p(s)}; });
}

void InProcessHarness::set_script(CommandSource source, CommandScript script) {
  if (source == CommandSource::Expert || source == CommandSource::None) {
    throw std::invalid_argument("the expert is built in; providers are for snn and external");
  }
  if (source == CommandSource::Snn && snn_) throw std::invalid_argument("the SNN source is the harness's own SNN");
  providers_[source] = std::move(script);
}

InProcessHarness::~InProcessHarness() = default;

EpisodeRecord InProcessHarness::run(const EpisodeRequest& request, std::span<const SourceSelect> selections,
                                    bool record) {
  start(request, selections, record);
  while (step_open_) advance();  // a failure drops the episode
  return finish();
}

void InProcessHarness::drop(const std::string& reason) {
  sim_.abort(reason);  // nothing if it already ended
  step_open_ = false;
  port_.reset();
  lockstep_.reset();
}

void InProcessHarness::start(const EpisodeRequest& request, std::span<const SourceSelect> selections, bool record) {
  if (const auto why = sim_.check_request(request)) throw std::invalid_argument("invalid episode request: " + *why);
  if (port_) drop("a new episode started");
  rec_ = {};
  if (record) {
    rec_.states.reserve(request.num_steps + 1);
    rec_.expert.reserve(request.num_steps);
    if (camera_) rec_.features.reserve(request.num_steps);
    if (snn_) rec_.snn.reserve(request.num_steps);
  }
  sim_.start(request);
  for (const auto& s : selections) sim_.submit_source_select(s);
  port_ = std::make_unique<InProcessPort>(expert_, camera_ ? &*camera_ : nullptr, snn_ ? &*snn_ : nullptr, providers_,
                                          frame_hook_, rec_, record);
  lockstep_ = std::make_unique<physics::LockstepEpisode>(sim_, /*await_features=*/false, 0.0);
  lockstep_->begin();
  step_open_ = lockstep_->open_step(*port_);
}

const OpenStep& InProcessHarness::open_step() const {
  if (!port_) throw std::logic_error("InProcessHarness::open_step: no episode started");
  return port_->open();
}

void InProcessHarness::answer(const VelocityCommand& command) {
  if (!step_open_) throw std::logic_error("InProcessHarness::answer: no step is open");
  port_->answer(command);
}

void InProcessHarness::advance() {
  if (!step_open_) throw std::logic_error("InProcessHarness::advance: no step is open");
  step_open_ = false;  // until the next step is open: a failure in between leaves none open
  try {
    step_open_ = lockstep_->close_step(*port_) && lockstep_->open_step(*port_);
  } catch (...) {
    drop("the episode failed");
    throw;
  }
}

EpisodeRecord InProcessHarness::finish() {
  if (step_open_ || !port_) throw std::logic_error("InProcessHarness::finish: the episode has not ended");
  if (port_->recording()) rec_.states.push_back(sim_.state());
  rec_.status = sim_.finish_status();
  port_.reset();
  lockstep_.reset();
  return std::move(rec_);
}

std::unique_ptr<InProcessHarness> make_worker_loop(const WorldConfig& world, const ClosedLoopConfigs& configs) {
  auto loop = std::make_unique<InProcessHarness>(world, configs.physics, configs.expert);
  loop->add_camera(configs.camera);
  loop->add_snn(configs.inference);
  return loop;
}

EpisodeRecord fly_requested(InProcessHarness& loop, const EpisodeRequest& request) {
  try {
    return loop.run(request);
  } catch (const std::invalid_argument& e) {
    throw std::runtime_error(fmt::format("physics rejected episode {}: {}", request.episode_id, e.what()));
  }
}

double final_error_m(const EpisodeStatus& status, const Eigen::Vector3d& target_W) {
  return (status.final_p_W - target_W).norm();
}

}  // namespace spikeservo::harness
