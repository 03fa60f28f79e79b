# snn_inference: the spiking policy flying from Features (Command source SNN, SnnTelemetry), with
# weights from a file at start and from the latched SnnWeights topic at episode boundaries.
spikeservo_library(spikeservo_snn_inference_core
  SOURCES src/snn_inference.cpp
  PUBLIC_DEPS spikeservo_common spikeservo_snn_core)

spikeservo_unit_test(snn_inference_core_test
  SOURCES test/snn_inference_test.cpp
  DEPS spikeservo_snn_inference_core)

# Its own binary: it links the malloc interposer to prove SnnInference::step does not allocate.
spikeservo_unit_test(snn_inference_alloc_test SOURCES test/snn_inference_alloc_test.cpp
  DEPS spikeservo_snn_inference_core spikeservo_alloc_counter)

spikeservo_library(spikeservo_snn_inference_node
  SOURCES node/snn_inference_node.cpp
  PUBLIC_DEPS spikeservo_snn_inference_core spikeservo_dds spikeservo_msg_adapters)
target_include_directories(spikeservo_snn_inference_node PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})

spikeservo_executable(spikeservo_snn_inference SOURCES main.cpp DEPS spikeservo_snn_inference_node)

spikeservo_benchmark(snn_inference_bench SOURCES bench/snn_inference_bench.cpp DEPS spikeservo_snn_inference_core)
