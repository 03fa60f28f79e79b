# In-process harness: physics + sources in one process, no DDS (the fast path and the reference).
spikeservo_library(spikeservo_harness
  SOURCES src/in_process_harness.cpp
  PUBLIC_DEPS spikeservo_physics_core spikeservo_expert_core)

spikeservo_unit_test(harness_test
  SOURCES test/in_process_harness_test.cpp
  DEPS spikeservo_harness)

spikeservo_benchmark(closed_loop_bench SOURCES bench/closed_loop_bench.cpp DEPS spikeservo_harness)
