# Privileged PID expert (services/expert). Per axis of W: v = kp*e + ki*integral(e) - kd*v,
# e = p* - p, clipped to v_max_mps. Target p* comes from world.yaml (task.target_W).
kp: [1.5, 1.5, 2.0]
ki: [0.02, 0.02, 0.04]
kd: [0.25, 0.25, 0.25]
integral_limit_ms: [0.5, 0.5, 0.3]
v_max_mps: [0.35, 0.35, 0.25]   # seed paper, section 2.1
yaw_rate_radps: 0.0
