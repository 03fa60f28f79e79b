#pragma once
// The same cores the services run, wired in one process without DDS: physics through the one
// lockstep stepper (LockstepEpisode), the expert, and, when added, the camera pipeline and the
// SNN (snn_inference's core) in the loop. It is the fast path for tests, tools, training and
// evaluation, and the reference a multi-process run must match bit for bit
// (tests/lockstep_test.cpp, the training and evaluation tests).
//
// Mirrors the services exactly: every source answers every non-terminal State (the expert keeps
// its integrator running while another source flies, the SNN its membrane state), the camera
// turns every non-terminal State into Features and the SNN answers those, and physics applies
// the active source's command by the same rules as the node. In process nobody answers late: a
// step without an answer from the active source is a missed deadline at once.

#include "spikeservo/camera/camera_pipeline.hpp"
#include "spikeservo/common/types.hpp"
#include "spikeservo/common/world_config.hpp"
#include "spikeservo/expert/pid_expert.hpp"
#include "spikeservo/physics/lockstep_episode.hpp"
#include "spikeservo/physics/physics_sim.hpp"
#include "spikeservo/snn_inference/snn_inference.hpp"

#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <span>
#include <vector>

namespace spikeservo::harness {

// Answers a State for a source other than the built-in expert and SNN (e.g. a test's external
// controller). It may answer with any command, as a DDS source could: physics judges it.
using CommandProvider = std::function<VelocityCommand(const VehicleState&)>;
// The same, sending any number of commands (none: no answer) in order, as a DDS writer could.
using CommandScript = std::function<std::vector<VelocityCommand>(const VehicleState&)>;
// Sees each camera frame with the Features made from it (the camera service's CameraImage).
using FrameHook = std::function<void(const FeatureVector&, const camera::CameraPipeline&)>;

// The step the sources were last shown (State(k) and what answered it as it was published).
struct OpenStep {
  VehicleState state;
  VelocityCommand expert;                 // the expert's answer (the imitation label)
  std::optional<FeatureVector> features;  // with the camera
  std::optional<snn_inference::SnnAnswer> snn;  // with the SNN
};

class InProcessPort;

struct EpisodeRecord {
  EpisodeStatus status;
  std::vector<VehicleState> states;        // State(0..n-1) as published, then the terminal State
  std::vector<VelocityCommand> expert;     // the expert's answer to each non-terminal State
  std::vector<FeatureVector> features;     // with the camera: Features of each non-terminal State
  std::vector<std::optional<snn_inference::SnnAnswer>> snn;  // with the SNN: its answer to each Features
};

class InProcessHarness {
 public:
  InProcessHarness(const WorldConfig& world, const physics::PhysicsConfig& physics, const expert::ExpertConfig& expert);

  // The camera in the loop, as the camera service: every non-terminal State becomes Features.
  void add_camera(const camera::CameraConfig& config);
  // The SNN as the SNN source, answering every Features sample as snn_inference does (needs the
  // camera). Weights: load_file() or offer() on the returned core.
  snn_inference::SnnInference& add_snn(const snn_inference::SnnInferenceConfig& config);
  void set_provider(CommandSource source, CommandProvider provider);
  void set_frame_hook(FrameHook hook) { frame_hook_ = std::move(hook); }
  void set_script(CommandSource source, CommandScript script);

  // Runs one episode. `selections` are submitted before State(0): a next-step selection applies
  // at once, a scheduled one at its step. With record = false only the status is kept.
  EpisodeRecord run(const EpisodeRequest& request, std::span<const SourceSelect> selections = {}, bool record = true);

  // The same episode one step at a time, for a driver that is a source itself and answers after
  // it has seen State(k) (the Python environment), as a DDS source does. run() is
  // `start(); while (step_open()) advance(); finish()`.
  //   start():   physics starts the request, State(0) goes to every source (a bad request:
  //              std::invalid_argument, nothing started). An episode still in flight is dropped.
  //   answer():  a command for the open step, judged by physics with the providers' answers.
  //   advance(): closes the open step (integrates it) and opens the next unless the episode ended.
  //   finish():  the record and the final status, once no step is open.
  void start(const EpisodeRequest& request, std::span<const SourceSelect> selections = {}, bool record = true);
  [[nodiscard]] bool step_open() const { return step_open_; }
  [[nodiscard]] const OpenStep& open_step() const;
  void answer(const VelocityCommand& command);
  void advance();
  EpisodeRecord finish();

  [[nodiscard]] physics::PhysicsSim& sim() { return sim_; }
  [[nodiscard]] snn_inference::SnnInference* snn() { return snn_ ? &*snn_ : nullptr; }
  [[nodiscard]] camera::CameraPipeline* camera() { return camera_ ? &*camera_ : nullptr; }

  InProcessHarness(const InProcessHarness&) = delete;
  InProcessHarness& operator=(const InProcessHarness&) = delete;
  ~InProcessHarness();

 private:
  const WorldConfig& world_;
  physics::PhysicsSim sim_;
  expert::PidExpert expert_;
  std::optional<camera::CameraConfig> camera_config_;
  std::optional<camera::CameraPipeline> camera_;
  std::optional<snn_inference::SnnInference> snn_;
  std::map<CommandSource, CommandScript> providers_;
  FrameHook frame_hook_;
  // The episode in flight (start() .. finish()); drop() forgets it, aborted.
  void drop(const std::string& reason);
  std::unique_ptr<InProcessPort> port_;
  std::unique_ptr<physics::LockstepEpisode> lockstep_;
  EpisodeRecord rec_;
  bool step_open_ = false;
};

struct ClosedLoopConfigs;

// A worker set's whole closed loop: physics, expert, camera and snn_inference's core (no weights
// yet) from `configs`, which with `world` must outlive it.
std::unique_ptr<InProcessHarness> make_worker_loop(const WorldConfig& world, const ClosedLoopConfigs& configs);
// `loop.run(request)` as a worker's physics answers a request: one it would refuse is a
// std::runtime_error ("physics rejected episode N: why"), as a REJECTED status is for its requester.
EpisodeRecord fly_requested(InProcessHarness& loop, const EpisodeRequest& request);

// ||final position - target|| [m].
double final_error_m(const EpisodeStatus& status, const Eigen::Vector3d& target_W);

}  // namespace spikeservo::harness
