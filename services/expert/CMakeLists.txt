spikeservo_library(spikeservo_expert_core
  SOURCES src/pid_expert.cpp
  PUBLIC_DEPS spikeservo_common)

spikeservo_unit_test(expert_core_test
  SOURCES test/pid_expert_test.cpp
  DEPS spikeservo_expert_core)
