# Multi-process tests: real binaries over real DDS, one DDS domain per test process.
add_subdirectory(support)

spikeservo_unit_test(lockstep_test
  SOURCES lockstep_test.cpp
  DEPS spikeservo_test_support spikeservo_harness spikeservo_dds spikeservo_msg_adapters nlohmann_json::nlohmann_json
  LABELS multiprocess
  TIMEOUT 180)
# The tests start these binaries through deploy/up.sh.
add_dependencies(lockstep_test spikeservo spikeservo_physics spikeservo_expert)

spikeservo_benchmark(lockstep_bench
  SOURCES bench/lockstep_bench.cpp
  DEPS spikeservo_test_support spikeservo_dds spikeservo_msg_adapters spikeservo_expert_core)
if(TARGET lockstep_bench)
  add_dependencies(lockstep_bench spikeservo spikeservo_physics spikeservo_expert spikeservo_camera spikeservo_viewer)
endif()

spikeservo_unit_test(camera_service_test
  SOURCES camera_test.cpp
  DEPS spikeservo_test_support spikeservo_harness spikeservo_dds spikeservo_msg_adapters opencv_imgcodecs
  LABELS multiprocess
  TIMEOUT 180)
add_dependencies(camera_service_test spikeservo spikeservo_physics spikeservo_expert spikeservo_camera)

spikeservo_unit_test(snn_services_test
  SOURCES snn_services_test.cpp
  DEPS spikeservo_test_support spikeservo_dds spikeservo_msg_adapters spikeservo_snn_core nlohmann_json::nlohmann_json
  LABELS multiprocess
  TIMEOUT 480)  # above the longest case's own limit (the paper recipe's two smoke seeds, 360 s)
add_dependencies(snn_services_test spikeservo spikeservo-snn spikeservo_physics spikeservo_expert spikeservo_camera
                 spikeservo_snn_inference spikeservo_snn_learner)

spikeservo_unit_test(security_service_test
  SOURCES security_test.cpp
  DEPS spikeservo_test_support spikeservo_dds spikeservo_msg_adapters nlohmann_json::nlohmann_json
  LABELS multiprocess
  TIMEOUT 180)
add_dependencies(security_service_test spikeservo spikeservo-snn spikeservo_physics spikeservo_expert)
add_subdirectory(faults)

# Another vendor's DDS against the services: Cyclone DDS's C API, types from idl/ by its idlc.
add_subdirectory(interop)
spikeservo_unit_test(interop_test
  SOURCES interop_test.cpp
  DEPS spikeservo_test_support spikeservo_harness spikeservo_dds spikeservo_msg_adapters nlohmann_json::nlohmann_json
  LABELS multiprocess
  TIMEOUT 400)
add_dependencies(interop_test spikeservo spikeservo_physics spikeservo_expert spikeservo_cyclone_client)

# The viewer against Foxglove's own client (Node.js, tests/viewer_client; deploy/setup.sh installs it).
spikeservo_unit_test(viewer_test
  SOURCES viewer_test.cpp
  DEPS spikeservo_test_support spikeservo_common nlohmann_json::nlohmann_json
  LABELS multiprocess
  TIMEOUT 600)  # above its two cases' own limits (240 s each)
add_dependencies(viewer_test spikeservo spikeservo_physics spikeservo_expert spikeservo_camera spikeservo_viewer)

spikeservo_unit_test(multihost_test
  SOURCES multihost_test.cpp
  DEPS spikeservo_test_support nlohmann_json::nlohmann_json
  LABELS multiprocess
  TIMEOUT 400)
add_dependencies(multihost_test spikeservo spikeservo_physics spikeservo_expert spikeservo_camera
                 spikeservo_snn_inference spikeservo_snn_learner)

spikeservo_unit_test(cleanup_test
  SOURCES cleanup_test.cpp
  DEPS spikeservo_test_support
  LABELS multiprocess
  TIMEOUT 180)
add_dependencies(cleanup_test spikeservo spikeservo_physics spikeservo_expert)

# A participant the multi-host tests start on a host of their own: an intruder, or a control.
spikeservo_executable(spikeservo_test_peer
  SOURCES tools/test_peer.cpp
  DEPS spikeservo_test_support spikeservo_dds spikeservo_msg_adapters nlohmann_json::nlohmann_json)

spikeservo_unit_test(secure_multihost_test
  SOURCES secure_multihost_test.cpp
  DEPS spikeservo_test_support nlohmann_json::nlohmann_json
  LABELS multiprocess
  TIMEOUT 300)
add_dependencies(secure_multihost_test spikeservo spikeservo_physics spikeservo_expert spikeservo_camera
                 spikeservo_snn_inference spikeservo_snn_learner spikeservo_test_peer)

spikeservo_unit_test(sweep_test
  SOURCES sweep_test.cpp
  DEPS spikeservo_test_support nlohmann_json::nlohmann_json
  LABELS multiprocess
  TIMEOUT 480)  # above the sum of its commands' own limits
add_dependencies(sweep_test spikeservo)

# deploy/report's evidence and seed-spread scripts on made-up evaluations (pytest, Debian's
# python3-pytest; matplotlib and PyYAML as deploy/setup.sh installs them).
add_test(NAME report_scripts_test
  COMMAND ${SPIKESERVO_PYTHON} -m pytest -q -p no:cacheprovider ${SPIKESERVO_SOURCE_DIR}/deploy/report/test
  WORKING_DIRECTORY ${CMAKE_BINARY_DIR})
set_tests_properties(report_scripts_test PROPERTIES LABELS unit TIMEOUT 120 ENVIRONMENT "PYTHONDONTWRITEBYTECODE=1")

# The ROS 2 message package (ros2/spikeservo_msgs) against idl/: same names, fields, order, bounds.
add_test(NAME ros2_msgs_test
  COMMAND ${SPIKESERVO_PYTHON} -m pytest -q -p no:cacheprovider ${SPIKESERVO_SOURCE_DIR}/ros2/spikeservo_msgs/test
  WORKING_DIRECTORY ${CMAKE_BINARY_DIR})
set_tests_properties(ros2_msgs_test PROPERTIES LABELS unit TIMEOUT 120 ENVIRONMENT "PYTHONDONTWRITEBYTECODE=1")

spikeservo_unit_test(workers_test
  SOURCES workers_test.cpp
  DEPS spikeservo_test_support nlohmann_json::nlohmann_json
  LABELS multiprocess
  TIMEOUT 400)
add_dependencies(workers_test spikeservo spikeservo_physics spikeservo_expert spikeservo_camera
                 spikeservo_snn_inference spikeservo_snn_learner)

if(SPIKESERVO_BUILD_PYTHON)
  spikeservo_unit_test(python_env_test
    SOURCES python_env_test.cpp
    DEPS spikeservo_test_support spikeservo_common nlohmann_json::nlohmann_json
    LABELS multiprocess
    TIMEOUT 180)
  target_compile_definitions(python_env_test PRIVATE SPIKESERVO_PYTHON="${SPIKESERVO_PYTHON}")
  add_dependencies(python_env_test spikeservo spikeservo_physics spikeservo_expert spikeservo_python)
endif()
