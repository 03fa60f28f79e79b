# The paper's memoryless readout (no leaky output) at the default sizes: an exported-C variant
# whose weights the build draws with `spikeservo-snn init` (services/snn_core/CMakeLists.txt).
model:
  output_decay: 0.0
