# common/: the DDS-free core library every service uses, the Fast DDS layer, and the adapters
# between domain types and generated messages.

spikeservo_library(spikeservo_common
  SOURCES src/types.cpp src/config.cpp src/world_config.cpp src/initial_pose.cpp src/paths.cpp
          src/logging.cpp src/service_options.cpp src/process_tuning.cpp src/episode_ids.cpp src/worker_namespace.cpp
          src/domain_json.cpp
  PUBLIC_DEPS Eigen3::Eigen yaml-cpp spdlog::spdlog CLI11::CLI11 nlohmann_json::nlohmann_json)
target_compile_definitions(spikeservo_common PRIVATE SPIKESERVO_SOURCE_DIR="${SPIKESERVO_SOURCE_DIR}")

add_subdirectory(dds)
add_subdirectory(msgs)

spikeservo_unit_test(common_test
  SOURCES test/config_test.cpp test/world_config_test.cpp test/rng_test.cpp test/service_options_test.cpp
          test/types_test.cpp test/episode_tracker_test.cpp test/episode_progress_test.cpp
          test/domain_json_test.cpp test/process_tuning_test.cpp
  DEPS spikeservo_common)
