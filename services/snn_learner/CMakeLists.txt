# snn_learner: seed paper Algorithm 1 as the service that drives the episodes (docs/snn.md).
spikeservo_library(spikeservo_snn_learner_core
  SOURCES src/learner_config.cpp src/episode_planner.cpp src/episode_recorder.cpp src/snn_learner.cpp
          src/progress_line.cpp src/training_progress.cpp
  PUBLIC_DEPS spikeservo_common spikeservo_snn_core nlohmann_json::nlohmann_json)

spikeservo_unit_test(snn_learner_core_test
  SOURCES test/snn_learner_test.cpp test/training_scheduler_test.cpp
  DEPS spikeservo_snn_learner_core)

spikeservo_benchmark(snn_learner_bench SOURCES bench/snn_learner_bench.cpp DEPS spikeservo_snn_learner_core)

spikeservo_library(spikeservo_snn_learner_node
  SOURCES node/snn_learner_node.cpp
  PUBLIC_DEPS spikeservo_snn_learner_core spikeservo_dds spikeservo_msg_adapters)
target_include_directories(spikeservo_snn_learner_node PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})

spikeservo_executable(spikeservo_snn_learner SOURCES main.cpp DEPS spikeservo_snn_learner_node)
