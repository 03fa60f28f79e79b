# In-process harness: the whole closed loop in one process, no DDS (the fast path and the reference):
# physics through the lockstep stepper, the expert, and optionally the camera pipeline and the SNN.
spikeservo_library(spikeservo_harness
  SOURCES src/in_process_harness.cpp
  PUBLIC_DEPS spikeservo_physics_core spikeservo_expert_core spikeservo_camera_core spikeservo_snn_inference_core)

spikeservo_unit_test(harness_test
  SOURCES test/in_process_harness_test.cpp
  DEPS spikeservo_harness)

spikeservo_benchmark(closed_loop_bench SOURCES bench/closed_loop_bench.cpp DEPS spikeservo_harness)
