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

# init's default model is snn_inference's (its config struct has one owner: the inference core).
spikeservo_executable(spikeservo-snn SOURCES tools/spikeservo_snn.cpp DEPS spikeservo_snn_core spikeservo_snn_inference_core)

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

# --- The policy exported as C99 (docs/onboard.md) ----------------------------------------------
# At build time spikeservo-snn export-c writes modules into the build tree (nothing generated is
# committed): the weights of a real evaluation run (test/data/onboard) under the default prefix,
# for the tests, the benchmark and the emulated STM32F405 build (deploy/mcu), plus two variants
# from seeded initial weights (the paper's memoryless readout; two leaky stages at sizes that are
# not multiples of a block).
if(SPIKESERVO_BUILD_TESTS OR SPIKESERVO_BUILD_BENCHMARKS)
  set(SNN_ONBOARD_DATA ${CMAKE_CURRENT_SOURCE_DIR}/test/data/onboard)
  set(SNN_C_EXPORT_DIR ${CMAKE_CURRENT_BINARY_DIR}/c_export)
  set(SNN_ONBOARD_WEIGHTS ${SNN_ONBOARD_DATA}/eval_weights.safetensors)
  set(SNN_ONBOARD_OBS ${SNN_ONBOARD_DATA}/eval_obs.csv)

  # spikeservo_snn_export_c(<prefix> <weights>): <prefix>.h/.c in ${SNN_C_EXPORT_DIR}/<prefix>.
  function(spikeservo_snn_export_c prefix weights)
    set(dir ${SNN_C_EXPORT_DIR}/${prefix})
    add_custom_command(OUTPUT ${dir}/${prefix}.h ${dir}/${prefix}.c
      COMMAND spikeservo-snn export-c --weights ${weights} --out ${dir} --prefix ${prefix}
      DEPENDS spikeservo-snn ${weights}
      COMMENT "export-c ${prefix}"
      VERBATIM)
  endfunction()

  # spikeservo_snn_seeded_weights(<name> <seed> <config.yaml>): ${SNN_C_EXPORT_DIR}/<name>.safetensors.
  function(spikeservo_snn_seeded_weights name seed config)
    add_custom_command(OUTPUT ${SNN_C_EXPORT_DIR}/${name}.safetensors
      COMMAND spikeservo-snn init --seed ${seed} --config ${config} --out ${SNN_C_EXPORT_DIR}/${name}.safetensors
      DEPENDS spikeservo-snn ${config}
      VERBATIM)
  endfunction()

  # The generated C: C99, no FMA contraction (the reference's rounding), every warning an error.
  function(spikeservo_exported_c_flags target)
    set_target_properties(${target} PROPERTIES C_STANDARD 99 C_STANDARD_REQUIRED ON C_EXTENSIONS OFF)
    target_compile_options(${target} PRIVATE -ffp-contract=off -Wall -Wextra -Wpedantic -Wshadow -Wconversion
                                             -Wdouble-promotion -Wstrict-prototypes)
    if(SPIKESERVO_WERROR)
      target_compile_options(${target} PRIVATE -Werror)
    endif()
  endfunction()

  spikeservo_snn_export_c(spikeservo_policy ${SNN_ONBOARD_WEIGHTS})
  add_library(spikeservo_policy_c STATIC ${SNN_C_EXPORT_DIR}/spikeservo_policy/spikeservo_policy.c)
  target_include_directories(spikeservo_policy_c PUBLIC ${SNN_C_EXPORT_DIR}/spikeservo_policy)
  target_link_libraries(spikeservo_policy_c PUBLIC m)
  spikeservo_exported_c_flags(spikeservo_policy_c)
  if(TARGET snn_bench)
    target_link_libraries(snn_bench PRIVATE spikeservo_policy_c)
    target_compile_definitions(snn_bench PRIVATE SNN_ONBOARD_WEIGHTS="${SNN_ONBOARD_WEIGHTS}"
                                                 SNN_ONBOARD_OBS="${SNN_ONBOARD_OBS}")
  endif()
endif()

if(SPIKESERVO_BUILD_TESTS)
  spikeservo_snn_seeded_weights(paper_readout 11 ${SNN_ONBOARD_DATA}/paper_readout.yaml)
  spikeservo_snn_seeded_weights(two_stages 12 ${SNN_ONBOARD_DATA}/two_stages.yaml)
  spikeservo_snn_export_c(paper_readout ${SNN_C_EXPORT_DIR}/paper_readout.safetensors)
  spikeservo_snn_export_c(two_stages ${SNN_C_EXPORT_DIR}/two_stages.safetensors)
  # c_module_probe.c includes the `probe` module's .c to reach its static exp, tanh and weights.
  spikeservo_snn_export_c(probe ${SNN_ONBOARD_WEIGHTS})
  add_library(snn_c_test_modules STATIC
    ${SNN_C_EXPORT_DIR}/paper_readout/paper_readout.c
    ${SNN_C_EXPORT_DIR}/two_stages/two_stages.c
    test/support/c_module_probe.c)
  set_source_files_properties(test/support/c_module_probe.c PROPERTIES OBJECT_DEPENDS ${SNN_C_EXPORT_DIR}/probe/probe.c)
  target_include_directories(snn_c_test_modules PUBLIC
    ${SNN_C_EXPORT_DIR}/paper_readout ${SNN_C_EXPORT_DIR}/two_stages ${SNN_C_EXPORT_DIR}/probe
    ${CMAKE_CURRENT_SOURCE_DIR}/test/support)
  target_link_libraries(snn_c_test_modules PUBLIC m)
  spikeservo_exported_c_flags(snn_c_test_modules)

  spikeservo_unit_test(snn_c_module_test
    SOURCES test/c_module_test.cpp
    DEPS spikeservo_snn_core spikeservo_policy_c snn_c_test_modules)
  if(TARGET snn_c_module_test)
    target_compile_definitions(snn_c_module_test PRIVATE
      SNN_ONBOARD_WEIGHTS="${SNN_ONBOARD_WEIGHTS}" SNN_ONBOARD_OBS="${SNN_ONBOARD_OBS}"
      SNN_ONBOARD_FLOWN="${SNN_ONBOARD_DATA}/eval_flown.csv"
      SNN_PAPER_READOUT_WEIGHTS="${SNN_C_EXPORT_DIR}/paper_readout.safetensors"
      SNN_TWO_STAGES_WEIGHTS="${SNN_C_EXPORT_DIR}/two_stages.safetensors")
  endif()
endif()

# The emulated STM32F405 build of the exported module and its host twin (deploy/mcu).
include(${PROJECT_SOURCE_DIR}/deploy/mcu/mcu.cmake)
