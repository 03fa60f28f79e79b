# evaluator: SNN against expert from the same initial poses. The core scores recorded
# runs; the runner (node/) flies them over DDS for `spikeservo evaluate`.
spikeservo_library(spikeservo_evaluator_core
  SOURCES src/eval_metrics.cpp src/eval_recording.cpp src/evaluation.cpp
  PUBLIC_DEPS spikeservo_common spikeservo_snn_core spikeservo_camera_core nlohmann_json::nlohmann_json opencv_imgcodecs)

spikeservo_unit_test(evaluator_core_test
  SOURCES test/eval_metrics_test.cpp test/eval_recording_test.cpp
  DEPS spikeservo_evaluator_core)

spikeservo_library(spikeservo_evaluator_node
  SOURCES node/eval_runner.cpp node/camera_image_frame.cpp
  PUBLIC_DEPS spikeservo_evaluator_core spikeservo_dds spikeservo_msg_adapters spikeservo_snn_core spikeservo_camera_core
              opencv_imgcodecs)
target_include_directories(spikeservo_evaluator_node PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
