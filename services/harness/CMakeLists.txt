# In-process harness: the whole closed loop in one process, no DDS (the fast path and the reference):
# physics through the lockstep stepper, the expert, and optionally the camera pipeline and the SNN.
spikeservo_library(spikeservo_harness
  SOURCES src/in_process_harness.cpp src/closed_loop_configs.cpp
  PUBLIC_DEPS spikeservo_physics_core spikeservo_expert_core spikeservo_camera_core spikeservo_snn_inference_core)

# Training and evaluation in process: the learner's core, or the evaluation, driving N harnesses on
# threads (`spikeservo train --in-process`, `spikeservo evaluate --in-process`).
spikeservo_library(spikeservo_in_process
  SOURCES src/worker_threads.cpp src/in_process_training.cpp src/in_process_evaluation.cpp
  PUBLIC_DEPS spikeservo_harness spikeservo_snn_learner_core spikeservo_evaluator_core opencv_imgproc)

spikeservo_unit_test(harness_test
  SOURCES test/in_process_harness_test.cpp
  DEPS spikeservo_harness)

spikeservo_unit_test(in_process_training_test
  SOURCES test/in_process_training_test.cpp
  DEPS spikeservo_in_process spikeservo_test_support)

spikeservo_benchmark(closed_loop_bench SOURCES bench/closed_loop_bench.cpp DEPS spikeservo_in_process)
