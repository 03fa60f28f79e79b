# physics: the DDS-free core (Bullet world, rotor model, firmware cascade, episode stepping),
# the node that wires it to topics, and a main of a few lines.
spikeservo_library(spikeservo_physics_core
  SOURCES src/vehicle_params.cpp src/motor_model.cpp src/firmware_pid.cpp src/mixer.cpp
          src/onboard_controller.cpp src/quadrotor_world.cpp src/physics_config.cpp src/physics_sim.cpp
          src/lockstep_episode.cpp
  PUBLIC_DEPS spikeservo_common PkgConfig::BULLET)

spikeservo_unit_test(physics_core_test
  SOURCES test/motor_model_test.cpp test/firmware_pid_test.cpp test/mixer_test.cpp
          test/onboard_controller_test.cpp test/physics_config_test.cpp test/physics_sim_test.cpp
          test/lockstep_episode_test.cpp
  DEPS spikeservo_physics_core)

spikeservo_benchmark(physics_bench SOURCES bench/physics_bench.cpp DEPS spikeservo_physics_core)

spikeservo_library(spikeservo_physics_node
  SOURCES node/physics_node.cpp
  PUBLIC_DEPS spikeservo_physics_core spikeservo_dds spikeservo_msg_adapters)
target_include_directories(spikeservo_physics_node PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})

spikeservo_executable(spikeservo_physics SOURCES main.cpp DEPS spikeservo_physics_node)
