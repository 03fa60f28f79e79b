spikeservo_library(spikeservo_test_support
  SOURCES src/domain_lease.cpp src/shm_files.cpp src/subprocess.cpp src/service_set.cpp src/keystore.cpp
          src/netns_hosts.cpp src/training_run.cpp
  PUBLIC_DEPS Threads::Threads nlohmann_json::nlohmann_json
  PRIVATE_DEPS GTest::gtest)
target_compile_definitions(spikeservo_test_support PRIVATE
  SPIKESERVO_SOURCE_DIR="${SPIKESERVO_SOURCE_DIR}" SPIKESERVO_BUILD_DIR="${CMAKE_BINARY_DIR}")
