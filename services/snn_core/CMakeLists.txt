# snn_core: the rate-decoded LIF policy (Norse LIFCell semantics), exact hand-written BPTT with the
# SuperSpike surrogate, torch-compatible Adam, safetensors checkpoints; DDS-free. The CLI
# spikeservo-snn replays a policy over recorded observations (docs/snn.md) and exports it as C99
# for a microcontroller (docs/onboard.md).
spikeservo_library(spikeservo_snn_core
  SOURCES src/snn_config.cpp src/snn_params.cpp src/snn_policy.cpp src/snn_bptt.cpp src/adam.cpp
          src/snn_trainer.cpp src/safetensors.cpp src/snn_checkpoint.cpp src/csv_table.cpp src/snn_weights_packet.cpp
          src/c_export.cpp
  PUBLIC_DEPS spikeservo_common
  # OpenSSL: the SHA-256 of the weights file in an exported module's provenance.
  PRIVATE_DEPS nlohmann_json::nlohmann_json ZLIB::ZLIB OpenSSL::Crypto)
target_compile_definitions(spikeservo_snn_core PRIVATE SPIKESERVO_VERSION="${PROJECT_VERSION}")

spikeservo_executable(spikeservo-snn SOURCES tools/spikeservo_snn.cpp DEPS spikeservo_snn_core)

spikeservo_unit_test(snn_core_test
  SOURCES test/lif_test.cpp test/snn_policy_test.cpp test/snn_gradient_test.cpp test/adam_test.cpp
          test/snn_learning_test.cpp test/snn_checkpoint_test.cpp test/csv_table_test.cpp test/snn_cli_test.cpp
          test/snn_weights_packet_test.cpp test/c_export_test.cpp
  DEPS spikeservo_snn_core nlohmann_json::nlohmann_json
  TIMEOUT 120)
if(TARGET snn_core_test)
  # The CLI end-to-end tests run the built binary.
  target_compile_definitions(snn_core_test PRIVATE SPIKESERVO_SNN_CLI="$<TARGET_FILE:spikeservo-snn>"
                                                   SPIKESERVO_TEST_VERSION="${PROJECT_VERSION}")
  add_dependencies(snn_core_test spikeservo-snn)
endif()

# The malloc interposer of the no-allocation tests (each its own binary): an object library, so
# its malloc always replaces glibc's in the binaries that link it.
if(SPIKESERVO_BUILD_TESTS)
  add_library(spikeservo_alloc_counter OBJECT test/support/alloc_counter.cpp)
  target_include_directories(spikeservo_alloc_counter PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/test/support)
  spikeservo_warnings(spikeservo_alloc_counter)
endif()
spikeservo_unit_test(snn_alloc_test SOURCES test/snn_alloc_test.cpp DEPS spikeservo_snn_core spikeservo_alloc_counter)

spikeservo_benchmark(snn_bench SOURCES bench/snn_bench.cpp DEPS spikeservo_snn_core)

