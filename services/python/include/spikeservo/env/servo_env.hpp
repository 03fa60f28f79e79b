#pragma once
// The simulator as a reinforcement-learning environment (the Python module's core, DDS-free):
// one closed loop of the in-process harness (physics through the one lockstep stepper, the
// expert, the camera) in which the caller is the EXTERNAL source. reset() starts an episode and
// shows State(0); step(action) answers the open step as an EXTERNAL command, which physics judges
// and applies by the same rules as over DDS, and shows the next State. So for a seed and an
// action sequence the States are those of `spikeservo episode --in-process --actions` and of the
// multi-process lockstep run with the same actions.
//
// Observation: the camera's o = [q, dx, dy, s, gx, gy], or with camera = false the privileged
// state [p_W - p*, v_W, q_WB (w, x, y, z), omega_B]. Gymnasium's rules: terminated when the
// vehicle crashed or left the flight box (or physics ended the episode otherwise), truncated
// when the step budget ran out.

#include "spikeservo/common/types.hpp"
#include "spikeservo/common/world_config.hpp"
#include "spikeservo/env/env_config.hpp"
#include "spikeservo/evaluator/eval_recording.hpp"
#include "spikeservo/harness/closed_loop_configs.hpp"
#include "spikeservo/harness/in_process_harness.hpp"

#include <opencv2/core.hpp>

#include <array>
#include <cstdint>
#include <filesystem>
#include <map>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

namespace spikeservo::env {

inline constexpr std::size_t kCameraObsDim = 6;
inline constexpr std::size_t kStateObsDim = 13;
inline constexpr std::size_t kMaxObsDim = kStateObsDim;

// Everything an environment is built from: the config directory's service files (physics,
// expert, camera; world.yaml), with overrides per service ("physics", "expert", "camera",
// "snn_inference", "env"), as `--service-set SERVICE:KEY=VALUE` takes them.
struct EnvSetup {
  WorldConfig world;
  harness::ClosedLoopConfigs services;
  EnvConfig env;
  bool camera = true;          // the observation is the camera's o (else the privileged state)
  bool camera_in_loop = true;  // the camera runs every step (for the observation, or for a recording)

  // Throws config::ConfigError naming the file, key or service that is wrong. `camera_in_loop`
  // defaults to `camera`.
  static EnvSetup load(const std::filesystem::path& config_dir, const std::vector<std::string>& service_sets,
                       bool camera, std::optional<bool> camera_in_loop = std::nullopt);
  [[nodiscard]] std::size_t obs_dim() const { return camera ? kCameraObsDim : kStateObsDim; }
};

// Stepping an environment that has no step open (never reset, ended, failed): the caller's
// mistake, raised to Python as ValueError.
class EnvStateError : public std::logic_error {
 public:
  using std::logic_error::logic_error;
};

// What reset() and step() show: the observation of the newest State and what came with it.
struct EnvStep {
  std::array<float, kMaxObsDim> obs{};  // the first obs_dim() are used
  double reward = 0.0;                  // 0 after reset()
  bool terminated = false;
  bool truncated = false;
  VehicleState state;                   // the newest State (the terminal one at the end)
  // The expert's command for `state`: the imitation label. NaN on the terminal State (nothing
  // follows it to label).
  Eigen::Vector3d expert_v_W = Eigen::Vector3d::Zero();
  bool marker_visible = false;          // with the camera; false without it
  EpisodeOutcome outcome = EpisodeOutcome::None;  // None while the episode runs
  std::uint64_t seed = 0;               // the episode's seed
  [[nodiscard]] bool done() const { return terminated || truncated; }
};

class ServoEnv {
 public:
  // `setup` must outlive the environment. Episode seeds: reset(seed = s) flies seed s, each later
  // reset without a seed the next of s + stride, s + 2 stride, ... (a vector of n environments
  // gives environment i the seeds s + i + j n). Without any seed, the first comes from `seed`,
  // else from the operating system.
  ServoEnv(const EnvSetup& setup, std::optional<std::uint64_t> seed = std::nullopt, std::uint64_t seed_stride = 1,
           std::uint32_t first_episode_id = 1, std::uint32_t episode_id_stride = 1);
  ~ServoEnv();
  ServoEnv(const ServoEnv&) = delete;
  ServoEnv& operator=(const ServoEnv&) = delete;

  // Starts an episode with the seeded pose (or `p0_W`), EXTERNAL flying. A running episode is
  // dropped. A pose physics refuses: std::invalid_argument, and nothing changed (a running
  // episode runs on, the next seed is the same).
  const EnvStep& reset(std::optional<std::uint64_t> seed = std::nullopt,
                       const std::optional<Eigen::Vector3d>& p0_W = std::nullopt);
  // Starts exactly `request` (an evaluation's run: its seed, pose and source).
  const EnvStep& reset_to(const EpisodeRequest& request);
  // Answers the open step with `action_W` [m/s], clipped to env.action_v_max_mps, and shows the
  // next State. nullopt: no EXTERNAL answer (the request's own source flies, e.g. the expert).
  // A non-finite action: std::invalid_argument, the step stays open. No open step (never reset,
  // done, or failed): EnvStateError.
  const EnvStep& step(const std::optional<Eigen::Vector3d>& action_W);

  // The current camera view, the detection drawn, RGB (rendered for the newest State when the
  // camera is not in the loop).
  [[nodiscard]] cv::Mat render();

  // Records the episode started next as an evaluation run (evaluator::EvalRecording), the action
  // sent as the controller under test's command; take_run() returns it once the episode is done.
  void record_next(const evaluator::EvalJob& job, std::uint32_t steps);
  // What the controller under test reported for the open step (an SNN: its mean hidden spike rate
  // and spike count), recorded as the evaluation records SnnTelemetry.
  void record_telemetry(float mean_rate, std::uint32_t spike_count);
  std::optional<evaluator::EvalRun> take_run();

  [[nodiscard]] const EnvStep& last() const { return last_; }
  [[nodiscard]] bool episode_open() const { return loop_->step_open(); }
  [[nodiscard]] const EnvSetup& setup() const { return setup_; }
  [[nodiscard]] Eigen::Vector3d target_W() const { return setup_.world.task.target_W; }

 private:
  void show();  // the open step, or the end once the episode is over
  void show_open_step();
  void show_end(const EpisodeStatus& status);
  void fill_obs(const VehicleState& s, const FeatureVector* f);

  const EnvSetup& setup_;
  std::unique_ptr<harness::InProcessHarness> loop_;
  std::unique_ptr<camera::CameraPipeline> render_camera_;  // render() without the camera in the loop
  std::uint64_t next_seed_;
  std::uint64_t seed_stride_;
  std::uint32_t next_episode_id_;
  std::uint32_t episode_id_stride_;
  EnvStep last_;
  FeatureVector last_features_;  // with the camera in the loop: the newest State's
  std::optional<evaluator::EvalRecording> recording_;
  std::optional<evaluator::EvalRun> run_;
  std::optional<evaluator::EvalJob> pending_job_;
  std::uint32_t pending_steps_ = 0;
};

}  // namespace spikeservo::env
