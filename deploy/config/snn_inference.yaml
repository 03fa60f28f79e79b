# SNN inference service (services/snn_inference): the rate-decoded LIF policy answering every
# Features sample with a Command (source SNN) and an SnnTelemetry sample.
#
# Weights: the file below at start (`--weights FILE` overrides it), then any SnnWeights message
# (latched topic, from the learner or `spikeservo weights publish`). A message is checked when it
# arrives (version, format, CRC-32, tensors, model) and a bad one is rejected and logged; a good
# one is swapped in at the next episode boundary, where the LIF state is also reset.

# Safetensors weights file (relative to the working directory); empty = answer nothing until
# SnnWeights arrive (physics's watchdog then holds the vehicle).
weights_file: ""

# Accepted SnnWeights sets kept for episodes that name the version they fly (the learner's, with
# several workers in flight at once; EpisodeRequest.snn_weights_version). At least the number of
# workers plus one.
weights_kept: 8

# The model this service runs (docs/snn.md). Weights whose model.* metadata or tensor shapes
# differ are rejected; a file without metadata (e.g. saved by torch) is read with this one.
model:
  proj_hidden: 64             # fc1 outputs = LayerNorm width
  neurons: 128                # LIF layer width (paper 2.2)
  layer_norm_eps: 1e-5
  internal_steps: 8           # T, LIF steps per control step (paper 2.2)
  dt_s: 0.001
  tau_mem_inv_per_s: 10.0     # paper 2.2
  tau_syn_inv_per_s: 20.0     # paper 2.2: 5; the main job's recipe (docs/results.md)
  v_th: 0.3                   # paper 2.2
  v_leak: 0.0
  v_reset: 0.0
  surrogate_alpha: 100.0
  # The main job's recipe (docs/results.md, "Levers"); learner and snn_inference must agree.
  # Readout bound above the expert's limit (paper 2.1, eq. 7: [0.35, 0.35, 0.25]), with the flown
  # command clipped to that limit (docs/snn.md, "Command limit").
  v_max_mps: [0.5, 0.5, 0.35]
  command_limit_mps: [0.35, 0.35, 0.25]
  # Leaky output: output_stages low-passes y_t = d y_(t-1) + (1 - d) x_t per control step after the
  # readout. The paper's readout is memoryless (output_decay 0); three stages of 0.75 (lag 9 steps)
  # average the T = 8 spike-count noise (docs/snn.md, "Leaky output").
  output_decay: 0.75
  output_stages: 3
  # Primed start: 25 steps on the episode's first observation before its first command, so the
  # LIF state and the output stages do not start from rest (docs/snn.md, "Primed start"; the
  # paper: 0).
  prime_steps: 25
