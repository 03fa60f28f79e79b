spikeservo_library(spikeservo_expert_core
  SOURCES src/pid_expert.cpp
  PUBLIC_DEPS spikeservo_common)

spikeservo_unit_test(expert_core_test
  SOURCES test/pid_expert_test.cpp
  DEPS spikeservo_expert_core)

spikeservo_library(spikeservo_expert_node
  SOURCES node/expert_node.cpp
  PUBLIC_DEPS spikeservo_expert_core spikeservo_dds spikeservo_msg_adapters)
target_include_directories(spikeservo_expert_node PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})

spikeservo_executable(spikeservo_expert SOURCES main.cpp DEPS spikeservo_expert_node)
