# SNN learner (services/snn_learner): seed paper Algorithm 1 as the service that drives the
# episodes. Initial poses come from world.yaml (task.initial_min_W / initial_max_W); the SNN's
# model and training parameters are under `snn` (docs/snn.md cites each default).
episodes: 1000            # paper Algorithm 1
seed: 1                   # episode plans (poses, DAgger draws) and the initial weights
curriculum:               # rollout length: linear from start_steps to end_steps
  start_steps: 100        # paper
  end_steps: 600          # paper (24 s at 25 Hz)
  ramp_episodes: 0        # 0 = ramp over all episodes
dagger:                   # closed-loop fine-tuning: the SNN flies with probability beta
  beta: 0                 # 0 = the expert flies every step, as in the paper
  mode: episode           # episode | step
  start_episode: 0
publish_every: 1          # SnnWeights after every N episodes (and at the end)
checkpoint_every: 1       # checkpoint + log flush every N episodes (and at the end)
train_on_failed_episodes: true   # crashed / out-of-bounds episodes still carry expert labels
max_attempts: 3           # a dropped episode is re-run this often, then skipped (logged)
connect_timeout_s: 30
sample_grace_s: 2         # after FINISHED, wait this long for the last samples
episode_timeout_s: 0      # 0 = 10 s + 0.5 s per step
run_dir: ""               # "" = $SPIKESERVO_RUN_DIR, else ./run
snn:
  model:
    proj_hidden: 64
    neurons: 128
    layer_norm_eps: 1.0e-5
    internal_steps: 8
    dt_s: 0.001
    tau_mem_inv_per_s: 10
    tau_syn_inv_per_s: 20       # paper 2.2: 5; the main job's recipe (docs/results.md)
    v_th: 0.3
    v_leak: 0
    v_reset: 0
    surrogate_alpha: 100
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
  training:
    truncation_steps: 20
    loss:
      warmup_max_steps: 50
      warmup_fraction: 0.3
      bc_axis_weights: [1, 6, 3]
      rate_low: 0.05
      rate_high: 0.15       # paper: 0.18; a margin inside the evaluated band [0.05, 0.18]
      rate_penalty: step    # paper: episode (eq. 12 on the episode mean); step: each step's rate
      bc_weight: 1
      jerk_weight: 2        # paper: 0.02; the main job's recipe (docs/results.md)
      rate_weight: 1        # paper: 0.01; the main job's recipe
    optimiser:
      lr: 1.0e-3            # paper: 1e-4; the main job's recipe (docs/results.md, "Levers")
      beta1: 0.9
      beta2: 0.999
      eps: 1.0e-8
      weight_decay: 1.0e-6
