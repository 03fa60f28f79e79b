#include "spikeservo/env/servo_env.hpp"

#include "spikeservo/common/initial_pose.hpp"

#include <fmt/format.h>
#include <opencv2/imgproc.hpp>

#include <cmath>
#include <limits>
#include <random>
#include <stdexcept>

namespace spikeservo::env {

void RewardConfig::validate(const config::Checker& at) const {
  at.non_negative("distance_weight", distance_weight);
  at.non_negative("crash_penalty", crash_penalty);
  at.non_negative("out_of_bounds_penalty", out_of_bounds_penalty);
}

void EnvConfig::validate(const config::Checker& at) const {
  at.require(steps >= 1, "steps", "must be >= 1");
  at.all_positive("action_v_max_mps", action_v_max_mps);
  reward.validate(at.at("reward"));
}

EnvSetup EnvSetup::load(const std::filesystem::path& config_dir, const std::vector<std::string>& service_sets,
                        bool camera, std::optional<bool> camera_in_loop) {
  auto overrides = harness::parse_service_sets(service_sets);
  std::vector<std::string> env_sets, world_sets;
  if (auto it = overrides.find("env"); it != overrides.end()) {
    env_sets = std::move(it->second);
    overrides.erase(it);
  }
  if (auto it = overrides.find("world"); it != overrides.end()) {
    world_sets = std::move(it->second);
    overrides.erase(it);
  }
  EnvSetup s;
  s.camera = camera;
  s.camera_in_loop = camera_in_loop.value_or(camera) || camera;
  s.world = config::load_file<WorldConfig>(config_dir / "world.yaml", world_sets);
  s.services = harness::ClosedLoopConfigs::load(config_dir, overrides);
  s.env = config::load_file<EnvConfig>({}, env_sets);
  const auto& limit = s.services.physics.command_limits.v_max_mps;
  for (int i = 0; i < 3; ++i) {
    if (s.env.action_v_max_mps[i] > limit[i]) {
      throw config::ConfigError(fmt::format("env: action_v_max_mps[{}] = {} exceeds physics's command_limits.v_max_mps "
                                            "[{}] = {}: physics would reject such a command",
                                            i, s.env.action_v_max_mps[i], i, limit[i]));
    }
  }
  return s;
}

ServoEnv::ServoEnv(const EnvSetup& setup, std::optional<std::uint64_t> seed, std::uint64_t seed_stride,
                   std::uint32_t first_episode_id, std::uint32_t episode_id_stride)
    : setup_(setup),
      loop_(std::make_unique<harness::InProcessHarness>(setup.world, setup.services.physics, setup.services.expert)),
      next_seed_(seed ? *seed : std::random_device{}()),
      seed_stride_(seed_stride),
      next_episode_id_(first_episode_id),
      episode_id_stride_(episode_id_stride) {
  if (setup.camera_in_loop) loop_->add_camera(setup.services.camera);
}

ServoEnv::~ServoEnv() = default;

const EnvStep& ServoEnv::reset(std::optional<std::uint64_t> seed, const std::optional<Eigen::Vector3d>& p0_W) {
  EpisodeRequest r = seeded_request(next_episode_id_, seed.value_or(next_seed_), setup_.env.steps,
                                    setup_.world.task, CommandSource::External);
  if (p0_W) r.pose.p_W = *p0_W;
  return reset_to(r);
}

const EnvStep& ServoEnv::reset_to(const EpisodeRequest& request) {
  // A refused pose: std::invalid_argument before anything changes; else an episode in flight is
  // dropped, as a pre-empting request drops it.
  loop_->start(request, {}, /*record=*/false);
  next_seed_ = request.seed + seed_stride_;
  next_episode_id_ = request.episode_id + episode_id_stride_;
  recording_.reset();
  run_.reset();
  if (pending_job_) {
    recording_.emplace(*pending_job_, request.episode_id, pending_steps_, 0);
    pending_job_.reset();
  }
  last_ = EnvStep{};
  last_.seed = request.seed;
  show();
  return last_;
}

const EnvStep& ServoEnv::step(const std::optional<Eigen::Vector3d>& action_W) {
  if (!loop_->step_open()) {
    throw EnvStateError(last_.done()                    ? "the episode has ended (terminated or truncated): call reset()"
                        : last_.state.episode_id == 0   ? "no episode yet: call reset() first"
                                                        : "the episode failed: call reset()");
  }
  const VehicleState& s = loop_->open_step().state;
  if (action_W) {
    if (!action_W->allFinite()) throw std::invalid_argument("action holds a non-finite value");
    const Eigen::Vector3d& lim = setup_.env.action_v_max_mps;
    const VelocityCommand c{s.episode_id, s.step, CommandSource::External, action_W->cwiseMax(-lim).cwiseMin(lim), 0.0};
    loop_->answer(c);
    if (recording_) {
      VelocityCommand as_tested = c;
      as_tested.source = CommandSource::Snn;  // the evaluation's slot of the controller under test
      recording_->add_command(as_tested);
    }
  }
  loop_->advance();
  show();
  const VehicleState& now = last_.state;
  const RewardConfig& rw = setup_.env.reward;
  last_.reward = -rw.distance_weight * (now.body.p_W - setup_.world.task.target_W).norm() -
                 (now.crashed ? rw.crash_penalty : 0.0) - (now.out_of_bounds ? rw.out_of_bounds_penalty : 0.0);
  return last_;
}

void ServoEnv::show() {
  if (loop_->step_open()) {
    show_open_step();
  } else {
    show_end(loop_->finish().status);
  }
}

void ServoEnv::show_open_step() {
  const harness::OpenStep& o = loop_->open_step();
  last_.state = o.state;
  last_.expert_v_W = o.expert.v_W;
  last_.marker_visible = o.features && o.features->visible;
  last_.outcome = EpisodeOutcome::None;
  last_.terminated = last_.truncated = false;
  fill_obs(o.state, o.features ? &*o.features : nullptr);
  if (recording_) {
    recording_->add_state(o.state);
    if (o.features) recording_->add_features(*o.features);
    recording_->add_command(o.expert);
  }
}

void ServoEnv::show_end(const EpisodeStatus& status) {
  last_.state = loop_->sim().state();
  last_.expert_v_W.setConstant(std::numeric_limits<double>::quiet_NaN());
  last_.outcome = status.outcome;
  last_.truncated = status.outcome == EpisodeOutcome::Completed;
  last_.terminated = !last_.truncated;
  const FeatureVector* f = nullptr;
  if (camera::CameraPipeline* cam = loop_->camera()) f = &cam->process(last_.state);  // the final view
  last_.marker_visible = f != nullptr && f->visible;
  fill_obs(last_.state, f);
  if (recording_) {
    run_ = recording_->finish(status);
    recording_.reset();
  }
}

void ServoEnv::fill_obs(const VehicleState& s, const FeatureVector* f) {
  auto& obs = last_.obs;
  obs.fill(0.0F);
  if (f != nullptr) last_features_ = *f;  // render() draws its detection
  if (setup_.camera) {
    for (std::size_t i = 0; i < kCameraObsDim; ++i) obs[i] = f != nullptr ? f->o[i] : 0.0F;
    return;
  }
  const Eigen::Vector3d e = s.body.p_W - setup_.world.task.target_W;
  const auto& b = s.body;
  const std::array<double, kStateObsDim> v{e.x(),        e.y(),        e.z(),        b.v_W.x(),    b.v_W.y(),
                                           b.v_W.z(),    b.q_WB.w(),   b.q_WB.x(),   b.q_WB.y(),   b.q_WB.z(),
                                           b.omega_B.x(), b.omega_B.y(), b.omega_B.z()};
  for (std::size_t i = 0; i < kStateObsDim; ++i) obs[i] = static_cast<float>(v[i]);
}

cv::Mat ServoEnv::render() {
  camera::CameraPipeline* cam = loop_->camera();
  const VehicleState& s = last_.state;
  if (cam == nullptr) {
    if (!render_camera_) render_camera_ = std::make_unique<camera::CameraPipeline>(setup_.world, setup_.services.camera);
    cam = render_camera_.get();
  }
  const FeatureVector& f = render_camera_ ? render_camera_->process(s) : last_features_;
  cv::Mat bgr = evaluator::annotated_frame(cam->frame(), s.episode_id, s.step, f.visible, f.corners_px);
  cv::Mat rgb;
  cv::cvtColor(bgr, rgb, cv::COLOR_BGR2RGB);
  return rgb;
}

void ServoEnv::record_next(const evaluator::EvalJob& job, std::uint32_t steps) {
  pending_job_ = job;
  pending_steps_ = steps;
}

void ServoEnv::record_telemetry(float mean_rate, std::uint32_t spike_count) {
  if (!recording_ || !loop_->step_open()) return;
  const VehicleState& s = loop_->open_step().state;
  SnnTelemetrySample t;
  t.episode_id = s.episode_id;
  t.step = s.step;
  t.mean_rate = mean_rate;
  t.spike_count = spike_count;
  recording_->add_telemetry(t);
}

std::optional<evaluator::EvalRun> ServoEnv::take_run() { return std::exchange(run_, std::nullopt); }

}  // namespace spikeservo::env
