#pragma once
// The same cores the services run, wired in one process without DDS: physics, then every command
// source, in lockstep order. It is the fast path for tests and tools, and the reference that a
// multi-process run must match bit for bit (tests/lockstep_test.cpp).
//
// Mirrors the services exactly: every source answers every non-terminal State (the expert keeps
// its integrator running while another source flies), and physics applies the active one's.

#include "spikeservo/common/types.hpp"
#include "spikeservo/common/world_config.hpp"
#include "spikeservo/expert/pid_expert.hpp"
#include "spikeservo/physics/physics_sim.hpp"

#include <functional>
#include <map>
#include <span>
#include <vector>

namespace spikeservo::harness {

// Answers a State for a source other than the built-in expert (e.g. a test's external controller).
using CommandProvider = std::function<VelocityCommand(const VehicleState&)>;

struct EpisodeRecord {
  EpisodeStatus status;
  std::vector<VehicleState> states;        // State(0..n-1) as published, then the terminal State
  std::vector<VelocityCommand> expert;     // the expert's answer to each non-terminal State
};

class InProcessHarness {
 public:
  InProcessHarness(const WorldConfig& world, const physics::PhysicsConfig& physics, const expert::ExpertConfig& expert);

  void set_provider(CommandSource source, CommandProvider provider);
  // Runs one episode. `selections` are submitted before State(0): a next-step selection applies
  // at once, a scheduled one at its step. With record = false only the status is kept.
  EpisodeRecord run(const EpisodeRequest& request, std::span<const SourceSelect> selections = {}, bool record = true);

  [[nodiscard]] physics::PhysicsSim& sim() { return sim_; }

 private:
  physics::PhysicsSim sim_;
  expert::PidExpert expert_;
  std::map<CommandSource, CommandProvider> providers_;
};

// ||final position - target|| [m].
double final_error_m(const EpisodeStatus& status, const Eigen::Vector3d& target_W);

}  // namespace spikeservo::harness
