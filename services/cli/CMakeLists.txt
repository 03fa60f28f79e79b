# spikeservo: the operator CLI.
spikeservo_library(spikeservo_cli_core
  SOURCES src/cli_core.cpp
  PUBLIC_DEPS spikeservo_common nlohmann_json::nlohmann_json
  PRIVATE_DEPS spikeservo_snn_core)

spikeservo_unit_test(cli_core_test SOURCES test/cli_core_test.cpp DEPS spikeservo_cli_core)

spikeservo_executable(spikeservo
  SOURCES src/main.cpp
  DEPS spikeservo_cli_core spikeservo_dds spikeservo_msg_adapters spikeservo_harness spikeservo_in_process spikeservo_snn_inference_core spikeservo_evaluator_node opencv_imgcodecs opencv_imgproc)
