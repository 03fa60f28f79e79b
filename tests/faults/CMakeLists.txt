# Fault suite (docs/reliability.md): real binaries started by deploy/up.sh, each test on a DDS
# domain of its own; every TEST is its own ctest, so they run in parallel under ctest -j.
function(spikeservo_fault_test name source timeout)
  spikeservo_unit_test(${name}
    SOURCES ${source}
    DEPS spikeservo_test_support spikeservo_harness spikeservo_dds spikeservo_msg_adapters spikeservo_snn_core
         nlohmann_json::nlohmann_json
    LABELS multiprocess
    TIMEOUT ${timeout})
  add_dependencies(${name} spikeservo spikeservo-snn spikeservo_physics spikeservo_expert spikeservo_camera
                   spikeservo_snn_inference spikeservo_snn_learner)
endfunction()

spikeservo_fault_test(fault_hostile_input_test hostile_input_test.cpp 240)
spikeservo_fault_test(fault_kill_restart_test kill_restart_test.cpp 400)
spikeservo_fault_test(fault_files_test files_test.cpp 240)
spikeservo_fault_test(fault_late_join_test late_join_test.cpp 180)
