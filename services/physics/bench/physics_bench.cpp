// Hot paths of the physics core: one 1 kHz physics step, one 40 ms control step.
#include "spikeservo/physics/physics_sim.hpp"

#include <benchmark/benchmark.h>
#include "spikeservo/common/benchmark_main.hpp"

namespace spikeservo::physics {
namespace {

void BM_PhysicsStep(benchmark::State& state) {
  const WorldConfig world;
  const VehicleParams vehicle;
  QuadrotorWorld w(world, vehicle);
  w.reset(InitialPose{{0, 0, 100.0}, 0});
  const Eigen::Vector3d f(0, 0, vehicle.mass_kg * world.gravity_mps2), t(1e-7, -1e-7, 0);
  for (auto _ : state) {
    w.step(f, t, 1e-3);
    benchmark::DoNotOptimize(w.body());
  }
}
BENCHMARK(BM_PhysicsStep);

// A full control period: 40 x (controller + rotors + Bullet step), the unit lockstep pays per step.
void BM_ControlStep(benchmark::State& state) {
  const WorldConfig world;
  PhysicsConfig cfg;
  cfg.max_steps = 1u << 30;
  PhysicsSim sim(world, cfg);
  EpisodeRequest r;
  r.episode_id = 1;
  r.pose.p_W = {-1.0, 0.0, 1.0};
  r.num_steps = cfg.max_steps;
  sim.start(r);
  for (auto _ : state) {
    const VehicleState& s = sim.begin_step();
    sim.apply(VelocityCommand{1, s.step, CommandSource::Expert, Eigen::Vector3d(0.0, 0.0, 0.0), 0.0});
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_ControlStep);

}  // namespace
}  // namespace spikeservo::physics

SPIKESERVO_BENCHMARK_MAIN()
