# camera: renders the onboard view of the ArUco marker and reduces it to the SNN's observation.


spikeservo_library(spikeservo_camera_core
  SOURCES src/camera_config.cpp src/pinhole_camera.cpp src/scene_renderer.cpp src/aruco_detector.cpp
          src/event_simulator.cpp src/feature_extractor.cpp src/camera_pipeline.cpp src/frame_annotation.cpp
  PUBLIC_DEPS spikeservo_common opencv_core opencv_imgproc opencv_aruco)

spikeservo_unit_test(camera_core_test
  SOURCES test/pinhole_camera_test.cpp test/event_simulator_test.cpp test/camera_pipeline_test.cpp
          test/frame_annotation_test.cpp
  DEPS spikeservo_camera_core)

spikeservo_benchmark(camera_bench SOURCES bench/camera_bench.cpp DEPS spikeservo_camera_core)

spikeservo_library(spikeservo_camera_node
  SOURCES node/camera_node.cpp
  PUBLIC_DEPS spikeservo_camera_core spikeservo_dds spikeservo_msg_adapters)
target_include_directories(spikeservo_camera_node PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})

spikeservo_executable(spikeservo_camera SOURCES main.cpp DEPS spikeservo_camera_node)
