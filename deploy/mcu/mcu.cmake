# The exported policy on an STM32F405 (the Crazyflie 2.x MCU) under QEMU, and its host twin
# (docs/onboard.md). Included by services/snn_core/CMakeLists.txt, which exports the module
# (${SNN_C_EXPORT_DIR}/spikeservo_policy) and the recorded observations path (${SNN_ONBOARD_OBS}).
#
#   onboard_harness_host   deploy/mcu/harness.c built for the host (C99, -ffp-contract=off)
#   onboard_harness_mcu    the same for Cortex-M4F with Debian's gcc-arm-none-eabi and newlib:
#                          mcu/onboard_harness.elf, plus mcu/size.txt (arm-none-eabi-size of the
#                          ELF and of the module alone) and mcu/*.su (stack use per function)
#   snn_mcu_test           runs the ELF under qemu-system-arm -M netduinoplus2 and compares its
#                          output with the host build's; skipped (one line why) without the tools.
#   onboard_harness_mcu_weights  with -DSPIKESERVO_MCU_WEIGHTS=<weights file>: the same harness for
#                          that file's module, in mcu/weights/; built on request only (--target).
if(NOT SPIKESERVO_BUILD_TESTS)
  if(SPIKESERVO_MCU_WEIGHTS)
    message(WARNING "SPIKESERVO_MCU_WEIGHTS is ignored: the MCU harness is built with SPIKESERVO_BUILD_TESTS=ON")
  endif()
  return()
endif()

set(SNN_MCU_SOURCE_DIR ${PROJECT_SOURCE_DIR}/deploy/mcu)
set(SNN_MCU_BUILD_DIR ${CMAKE_CURRENT_BINARY_DIR}/mcu)
set(SNN_MCU_MODULE_DIR ${SNN_C_EXPORT_DIR}/spikeservo_policy)

add_custom_command(OUTPUT ${SNN_MCU_BUILD_DIR}/onboard_obs.inc
  COMMAND ${CMAKE_COMMAND} -DCSV=${SNN_ONBOARD_OBS} -DOUT=${SNN_MCU_BUILD_DIR}/onboard_obs.inc
          -P ${SNN_MCU_SOURCE_DIR}/csv_to_c.cmake
  DEPENDS ${SNN_ONBOARD_OBS} ${SNN_MCU_SOURCE_DIR}/csv_to_c.cmake
  VERBATIM)

# The host twin. The harness #includes the module's .c: the module's library target runs the
# export first, and OBJECT_DEPENDS rebuilds the harness when the module changes.
add_executable(onboard_harness_host ${SNN_MCU_SOURCE_DIR}/harness.c ${SNN_MCU_BUILD_DIR}/onboard_obs.inc)
set_source_files_properties(${SNN_MCU_BUILD_DIR}/onboard_obs.inc PROPERTIES HEADER_FILE_ONLY ON)
set_source_files_properties(${SNN_MCU_SOURCE_DIR}/harness.c PROPERTIES OBJECT_DEPENDS
                            "${SNN_MCU_MODULE_DIR}/spikeservo_policy.c;${SNN_MCU_MODULE_DIR}/spikeservo_policy.h")
add_dependencies(onboard_harness_host spikeservo_policy_c)
target_include_directories(onboard_harness_host PRIVATE ${SNN_MCU_MODULE_DIR} ${SNN_MCU_BUILD_DIR})
target_link_libraries(onboard_harness_host PRIVATE m)
spikeservo_exported_c_flags(onboard_harness_host)

find_program(SPIKESERVO_ARM_GCC arm-none-eabi-gcc)
find_program(SPIKESERVO_ARM_SIZE arm-none-eabi-size)
find_program(SPIKESERVO_QEMU_ARM qemu-system-arm)
set(mcu_skip "")
if(NOT SPIKESERVO_ARM_GCC OR NOT SPIKESERVO_ARM_SIZE)
  set(mcu_skip "arm-none-eabi-gcc not found: bash deploy/setup.sh installs gcc-arm-none-eabi and libnewlib-arm-none-eabi")
elseif(NOT EXISTS /usr/lib/arm-none-eabi/newlib/thumb/v7e-m+fp/hard/librdimon.a)
  set(mcu_skip "newlib for arm-none-eabi not found: bash deploy/setup.sh installs libnewlib-arm-none-eabi")
elseif(NOT SPIKESERVO_QEMU_ARM)
  set(mcu_skip "qemu-system-arm not found: bash deploy/setup.sh installs qemu-system-arm")
endif()

# spikeservo_mcu_harness(<target> <module dir> <out dir> [ALL]): <out dir>/onboard_harness.elf built
# from the module in <module dir>, with <out dir>/size.txt and the module's stack use (*.su).
function(spikeservo_mcu_harness target module_dir out_dir)
  cmake_parse_arguments(arg "ALL" "" "" ${ARGN})
  # Cortex-M4F with its single-precision FPU; -ffp-contract=off as on the host, or GCC fuses
  # multiply-adds into vfma and the results differ from the reference.
  set(cpu -mcpu=cortex-m4 -mthumb -mfpu=fpv4-sp-d16 -mfloat-abi=hard)
  set(cflags ${cpu} -O2 -g -ffp-contract=off -std=c99 -Wall -Wextra -Wdouble-promotion -Wconversion -Werror
             -ffunction-sections -fdata-sections)
  set(elf ${out_dir}/onboard_harness.elf)
  set(module_object ${out_dir}/spikeservo_policy.o)
  file(MAKE_DIRECTORY ${out_dir})
  add_custom_command(OUTPUT ${elf} ${module_object} ${out_dir}/size.txt
    # The module alone, as firmware would compile it: its flash (text + rodata) and stack use.
    COMMAND ${SPIKESERVO_ARM_GCC} ${cflags} -fstack-usage -c ${module_dir}/spikeservo_policy.c
            -o ${module_object}
    COMMAND ${SPIKESERVO_ARM_GCC} ${cflags} -DSPIKESERVO_MCU -I${module_dir} -I${SNN_MCU_BUILD_DIR}
            ${SNN_MCU_SOURCE_DIR}/startup_stm32f405.c ${SNN_MCU_SOURCE_DIR}/harness.c
            -nostartfiles --specs=rdimon.specs -T ${SNN_MCU_SOURCE_DIR}/stm32f405.ld -Wl,--gc-sections
            -Wl,-Map=${out_dir}/onboard_harness.map -lm -o ${elf}
    COMMAND sh -c "{ echo '# the module alone (arm-none-eabi-size -A)'; ${SPIKESERVO_ARM_SIZE} -A ${module_object}; echo '# the harness ELF'; ${SPIKESERVO_ARM_SIZE} ${elf}; } > ${out_dir}/size.txt"
    DEPENDS ${module_dir}/spikeservo_policy.c ${module_dir}/spikeservo_policy.h
            ${SNN_MCU_BUILD_DIR}/onboard_obs.inc ${SNN_MCU_SOURCE_DIR}/harness.c
            ${SNN_MCU_SOURCE_DIR}/startup_stm32f405.c ${SNN_MCU_SOURCE_DIR}/stm32f405.ld
    WORKING_DIRECTORY ${out_dir}
    COMMENT "arm-none-eabi-gcc: the exported policy's STM32F405 harness (${target})"
    VERBATIM)
  if(arg_ALL)
    add_custom_target(${target} ALL DEPENDS ${elf})
  else()
    add_custom_target(${target} DEPENDS ${elf})
  endif()
endfunction()

# Another weights file's cost on the MCU (docs/onboard.md, "What it costs on the MCU"): the same
# harness and recorded observations, the module exported from SPIKESERVO_MCU_WEIGHTS.
set(SPIKESERVO_MCU_WEIGHTS "" CACHE FILEPATH "weights for the extra harness onboard_harness_mcu_weights (empty: none)")

set(SNN_MCU_ELF "")
if(mcu_skip STREQUAL "")
  set(SNN_MCU_ELF ${SNN_MCU_BUILD_DIR}/onboard_harness.elf)
  spikeservo_mcu_harness(onboard_harness_mcu ${SNN_MCU_MODULE_DIR} ${SNN_MCU_BUILD_DIR} ALL)
  if(SPIKESERVO_MCU_WEIGHTS)
    if(NOT EXISTS ${SPIKESERVO_MCU_WEIGHTS})
      message(FATAL_ERROR "SPIKESERVO_MCU_WEIGHTS: no file ${SPIKESERVO_MCU_WEIGHTS} (-DSPIKESERVO_MCU_WEIGHTS= clears it)")
    endif()
    set(SNN_MCU_WEIGHTS_DIR ${SNN_MCU_BUILD_DIR}/weights)
    add_custom_command(OUTPUT ${SNN_MCU_WEIGHTS_DIR}/module/spikeservo_policy.h ${SNN_MCU_WEIGHTS_DIR}/module/spikeservo_policy.c
      COMMAND spikeservo-snn export-c --weights ${SPIKESERVO_MCU_WEIGHTS} --out ${SNN_MCU_WEIGHTS_DIR}/module
              --prefix spikeservo_policy
      DEPENDS spikeservo-snn ${SPIKESERVO_MCU_WEIGHTS}
      VERBATIM)
    spikeservo_mcu_harness(onboard_harness_mcu_weights ${SNN_MCU_WEIGHTS_DIR}/module ${SNN_MCU_WEIGHTS_DIR})
  endif()
elseif(SPIKESERVO_MCU_WEIGHTS)
  message(WARNING "SPIKESERVO_MCU_WEIGHTS is set but the MCU harness cannot be built: ${mcu_skip}")
endif()

spikeservo_unit_test(snn_mcu_test SOURCES ${SNN_MCU_SOURCE_DIR}/test/mcu_emulation_test.cpp DEPS spikeservo_common TIMEOUT 180)
if(TARGET snn_mcu_test)
  target_compile_definitions(snn_mcu_test PRIVATE
    SNN_HOST_HARNESS="$<TARGET_FILE:onboard_harness_host>" SNN_MCU_ELF="${SNN_MCU_ELF}"
    SNN_QEMU_ARM="${SPIKESERVO_QEMU_ARM}" SNN_MCU_SKIP_REASON="${mcu_skip}")
  add_dependencies(snn_mcu_test onboard_harness_host)
  if(TARGET onboard_harness_mcu)
    add_dependencies(snn_mcu_test onboard_harness_mcu)
  endif()
endif()
