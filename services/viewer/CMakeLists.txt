# viewer: the running system for Foxglove (docs/viewer.md). The WebSocket server is its own library,
# built as C++17 because websocketpp 0.8's headers do not compile as C++20; its header names no
# websocketpp type.
spikeservo_library(spikeservo_foxglove_server
  SOURCES src/foxglove_server.cpp
  PRIVATE_DEPS nlohmann_json::nlohmann_json spdlog::spdlog Threads::Threads)
set_target_properties(spikeservo_foxglove_server PROPERTIES CXX_STANDARD 17)

spikeservo_library(spikeservo_viewer_core
  SOURCES src/viewer_hub.cpp src/camera_jpeg_encoder.cpp
  PUBLIC_DEPS spikeservo_common spikeservo_foxglove_server spikeservo_evaluator_core nlohmann_json::nlohmann_json
              opencv_imgcodecs opencv_imgproc)

spikeservo_unit_test(viewer_core_test
  SOURCES test/viewer_hub_test.cpp test/camera_jpeg_encoder_test.cpp
  DEPS spikeservo_viewer_core)

spikeservo_unit_test(foxglove_server_test
  SOURCES test/foxglove_server_test.cpp
  DEPS spikeservo_foxglove_server nlohmann_json::nlohmann_json Threads::Threads)
if(TARGET foxglove_server_test)
  set_target_properties(foxglove_server_test PROPERTIES CXX_STANDARD 17)
endif()

spikeservo_library(spikeservo_viewer_node
  SOURCES node/viewer_node.cpp
  PUBLIC_DEPS spikeservo_viewer_core spikeservo_dds spikeservo_msg_adapters spikeservo_evaluator_node)
target_include_directories(spikeservo_viewer_node PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})

spikeservo_executable(spikeservo_viewer SOURCES main.cpp DEPS spikeservo_viewer_node)

spikeservo_benchmark(viewer_bench SOURCES bench/viewer_bench.cpp DEPS spikeservo_viewer_core)
