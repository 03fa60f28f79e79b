spikeservo_library(spikeservo_dds
  SOURCES src/participant.cpp src/endpoints.cpp src/wait_set.cpp src/shutdown_signal.cpp
          src/node_status_reporter.cpp src/node_runtime.cpp src/security.cpp src/topics.cpp src/peers.cpp
          src/source_selector.cpp src/throttle_filter.cpp src/node_directory.cpp
  PUBLIC_DEPS spikeservo_common spikeservo_msgs spikeservo_msg_adapters fastrtps fastcdr Threads::Threads)

spikeservo_unit_test(dds_test
  SOURCES test/endpoints_test.cpp test/shutdown_signal_test.cpp test/security_test.cpp test/peers_test.cpp
          test/throttle_filter_test.cpp test/node_directory_test.cpp
  DEPS spikeservo_dds spikeservo_test_support
  LABELS dds)

spikeservo_benchmark(dds_latency_bench SOURCES bench/dds_latency_bench.cpp DEPS spikeservo_dds spikeservo_test_support)
