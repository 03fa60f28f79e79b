# An exported-C variant away from every default: two leaky output stages, layer sizes that are not
# multiples of a kernel block, T = 5 (the rate is not a power-of-two fraction), a non-zero v_leak
# and a negative v_reset, a command limit under the readout bound on two axes (none on y), and a
# primed start (7 steps on the first observation). Weights
# drawn at build time with `spikeservo-snn init`.
model:
  proj_hidden: 21
  neurons: 37
  internal_steps: 5
  v_th: 0.25
  v_leak: 0.02
  v_reset: -0.05
  output_decay: 0.7
  output_stages: 2
  v_max_mps: [0.3, 0.4, 0.2]
  command_limit_mps: [0.01, 0, 0.005]
  prime_steps: 7
