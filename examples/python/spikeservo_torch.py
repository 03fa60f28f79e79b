"""The spikeservo SNN policy in plain PyTorch, operation for operation as the C++ core computes it.

The rate-decoded LIF policy of docs/snn.md (services/snn_core): per control step

    a1 = fc1(o)                      Linear(6, 64), each output summed in increasing input order
    y  = LayerNorm(a1)               biased variance, two sequential passes, eps 1e-5
    h  = y / (1 + exp(-y))           SiLU, with Eigen 3.4's float exp (what the C++ gets)
    x  = fc2(h)                      Linear(64, 128): the LIF input current, held for T steps
    T internal LIF steps (Norse's LIFCell order, below) -> spikes z_k
    rbar = sum_k z_k / T             rate decoding
    c  = v_max * tanh(readout(rbar)) Linear(128, 3)
    v_cmd = leaky output of c        `output_stages` low-passes with decay `output_decay`

The LIF state (v, i) and the leaky output's stages start at (v_leak, 0) and 0 at episode start and
carry from one control step to the next. With `prime_steps` > 0 the episode's first observation is
first run for that many steps, their commands discarded, and the state they leave is where the
episode starts (a constant for training, as the C++ detaches it). Every step is float32 and in the C++ order of operations,
so spike counts equal `spikeservo-snn replay`'s and commands agree to rounding (check_replay.py).

Training: the spike is the Heaviside step in the forward pass and SuperSpike's
1 / (alpha |u| + 1)^2 in the backward pass (u = v_dec - v_th, z not detached in the reset), with
the state detached every `truncation_steps` control steps, so torch autograd computes the same
gradient as the hand-written BPTT of services/snn_core/src/snn_bptt.cpp. `episode_loss` is the
project's loss (docs/snn.md, "Losses").

Weights: `save_safetensors` / `load_safetensors` read and write the safetensors container in pure
Python; a policy is saved with the project's `__metadata__` (format and model config), which
`spikeservo-snn` and snn_inference check against their own model config.
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import struct
import tempfile
from collections import OrderedDict
from typing import Any, Dict, Mapping, NamedTuple, Optional, Sequence, Tuple, Union

import numpy as np
import torch

__all__ = [
    "SnnModelConfig",
    "SnnLossConfig",
    "AdamConfig",
    "SnnTrainingConfig",
    "load_config",
    "SnnPolicy",
    "SnnState",
    "SnnController",
    "episode_loss",
    "warmup_steps",
    "make_optimiser",
    "schedule_learning_rate",
    "clamp_observation",
    "save_safetensors",
    "load_safetensors",
    "WEIGHTS_FORMAT",
    "TENSOR_NAMES",
]

OBS_DIM = 6  # o = [q, dx, dy, s, gx, gy] (paper eq. 1)
CMD_DIM = 3  # [vx, vy, vz], world frame, m/s
MAX_OUTPUT_STAGES = 4  # snn_config.hpp kMaxOutputStages
MAX_PRIME_STEPS = 1000  # snn_config.hpp kMaxPrimeSteps

WEIGHTS_FORMAT = "spikeservo-snn-weights"  # snn_checkpoint.hpp kWeightsFormat
TRAINING_FORMAT = "spikeservo-snn-training"
# The state_dict names, as a weights file holds them (snn_checkpoint.hpp).
TENSOR_NAMES = (
    "fc1.weight",
    "fc1.bias",
    "ln.weight",
    "ln.bias",
    "fc2.weight",
    "fc2.bias",
    "readout.weight",
    "readout.bias",
)

# The camera's observation range (common/include/spikeservo/common/types.hpp kObservationLo/Hi).
OBS_LO = np.array([0.0, -1.0, -1.0, 0.0, -1.0, -1.0], dtype=np.float32)
OBS_HI = np.array([1.0, 1.0, 1.0, 1.0, 1.0, 1.0], dtype=np.float32)


# --------------------------------------------------------------------------------------------
# Configuration: the same keys and defaults as services/snn_core/include/spikeservo/snn/snn_config.hpp


@dataclasses.dataclass
class SnnModelConfig:
    """`model:` section (snn_config.hpp SnnModelConfig; docs/snn.md cites every default)."""

    proj_hidden: int = 64  # fc1 outputs = LayerNorm width
    neurons: int = 128  # LIF layer width (paper 2.2)
    layer_norm_eps: float = 1e-5  # torch.nn.LayerNorm default
    internal_steps: int = 8  # T (paper 2.2)
    dt_s: float = 0.001  # Norse's default integration step
    tau_mem_inv_per_s: float = 10.0  # paper 2.2
    tau_syn_inv_per_s: float = 5.0  # paper 2.2
    v_th: float = 0.3  # paper 2.2
    v_leak: float = 0.0  # Norse default
    v_reset: float = 0.0  # Norse default
    surrogate_alpha: float = 100.0  # SuperSpike sharpness, Norse's default
    v_max_mps: Tuple[float, float, float] = (0.35, 0.35, 0.25)  # paper 2.1, eq. 7
    output_decay: float = 0.8  # leaky output d (this project; the paper's readout is 0)
    output_stages: int = 1
    command_limit_mps: Tuple[float, float, float] = (0.0, 0.0, 0.0)  # flown command's clip; 0: none
    prime_steps: int = 0  # steps run on an episode's first observation before its first command; 0: from rest

    def __post_init__(self) -> None:
        self.v_max_mps = tuple(float(v) for v in self.v_max_mps)
        self.command_limit_mps = tuple(float(v) for v in self.command_limit_mps)

    def validate(self) -> None:
        """The C++ range checks (snn_config.cpp SnnModelConfig::validate)."""

        def need(ok: bool, key: str, what: str) -> None:
            if not ok:
                raise ValueError(f"model.{key}: {what}")

        need(1 <= self.proj_hidden <= 4096, "proj_hidden", "must be in [1, 4096]")
        need(1 <= self.neurons <= 65536, "neurons", "must be in [1, 65536]")
        need(1e-12 <= self.layer_norm_eps <= 1.0, "layer_norm_eps", "must be in [1e-12, 1]")
        need(1 <= self.internal_steps <= 1024, "internal_steps", "must be in [1, 1024]")
        need(self.dt_s > 0, "dt_s", "must be positive")
        need(self.tau_mem_inv_per_s >= 0, "tau_mem_inv_per_s", "must be non-negative")
        need(self.tau_syn_inv_per_s >= 0, "tau_syn_inv_per_s", "must be non-negative")
        need(self.dt_s * self.tau_mem_inv_per_s <= 1.0, "tau_mem_inv_per_s", "dt_s * tau_mem_inv_per_s must be <= 1")
        need(self.dt_s * self.tau_syn_inv_per_s <= 1.0, "tau_syn_inv_per_s", "dt_s * tau_syn_inv_per_s must be <= 1")
        for key in ("v_th", "v_leak", "v_reset"):
            need(math.isfinite(getattr(self, key)), key, "must be finite")
        need(self.v_reset < self.v_th, "v_reset", "must be below v_th")
        need(self.surrogate_alpha > 0, "surrogate_alpha", "must be positive")
        need(len(self.v_max_mps) == 3 and all(v > 0 for v in self.v_max_mps), "v_max_mps", "must be 3 positive values")
        need(0.0 <= self.output_decay <= 0.999, "output_decay", "must be in [0, 0.999]")
        need(1 <= self.output_stages <= MAX_OUTPUT_STAGES, "output_stages", f"must be in [1, {MAX_OUTPUT_STAGES}]")
        need(len(self.command_limit_mps) == 3 and all(0 <= v < math.inf for v in self.command_limit_mps),
             "command_limit_mps", "must be 3 finite non-negative values (0: no clip)")
        need(all(math.isfinite(v) for v in self.v_max_mps), "v_max_mps", "must be finite")
        need(0 <= self.prime_steps <= MAX_PRIME_STEPS, "prime_steps", f"must be in [0, {MAX_PRIME_STEPS}]")

    def to_metadata(self) -> Dict[str, str]:
        """`model.<key>` strings as the C++ writes them ("model.v_th": "0.3")."""
        out = {}
        for f in dataclasses.fields(self):
            out["model." + f.name] = _yaml_scalar_text(getattr(self, f.name))
        # As snn_checkpoint.cpp written_model: an option at its "off" value is left out of the file.
        if not any(self.command_limit_mps):
            del out["model.command_limit_mps"]
        if self.prime_steps == 0:
            del out["model.prime_steps"]
        return out

    @classmethod
    def from_mapping(cls, m: Mapping[str, Any], where: str = "model") -> "SnnModelConfig":
        known = {f.name: f for f in dataclasses.fields(cls)}
        kwargs = {}
        for key, value in m.items():
            if key not in known:
                raise ValueError(f"{where}.{key}: unknown key")
            kwargs[key] = _coerce(value, known[key], f"{where}.{key}")
        cfg = cls(**kwargs)
        cfg.validate()
        return cfg

    @classmethod
    def from_metadata(cls, metadata: Mapping[str, str]) -> Optional["SnnModelConfig"]:
        """The model config a weights file carries, or None if it has no `model.*` entries.

        As the C++ reader (snn_checkpoint.cpp parse_model_metadata): a file with model metadata but
        without `model.output_decay` predates the leaky output and is read with output_decay 0.
        """
        model = {k[len("model."):]: v for k, v in metadata.items() if k.startswith("model.")}
        if not model:
            return None
        parsed = {}
        for key, text in model.items():
            if text.startswith("["):
                parsed[key] = [float(s) for s in text.strip("[] ").split(",")]
            else:
                parsed[key] = text
        parsed.setdefault("output_decay", "0")
        return cls.from_mapping(parsed, "__metadata__ model")

    def differences(self, other: "SnnModelConfig") -> Optional[str]:
        """The first key whose value differs ("v_th: 0.3 vs 0.5"), as snn_config.cpp first_difference."""
        for f in dataclasses.fields(self):
            a, b = _yaml_scalar_text(getattr(self, f.name)), _yaml_scalar_text(getattr(other, f.name))
            if a != b:
                return f"{f.name}: {a} vs {b}"
        return None


@dataclasses.dataclass
class SnnLossConfig:
    """`training.loss:` (snn_config.hpp SnnLossConfig): L = bc_weight L_bc + jerk_weight L_jerk + rate_weight L_rate."""

    warmup_max_steps: int = 50  # N_w = min(50, floor(0.3 T_ep)) (paper 2.3)
    warmup_fraction: float = 0.3
    bc_axis_weights: Tuple[float, float, float] = (1.0, 6.0, 3.0)  # paper eq. 10
    rate_low: float = 0.05  # paper eq. 12
    rate_high: float = 0.18
    rate_penalty: str = "episode"  # "episode" (paper eq. 12) or "step"
    bc_weight: float = 1.0  # paper 2.4
    jerk_weight: float = 0.02
    rate_weight: float = 0.01

    def validate(self) -> None:
        if not 0.0 <= self.rate_low <= self.rate_high <= 1.0:
            raise ValueError("training.loss.rate_low/rate_high: need 0 <= rate_low <= rate_high <= 1")
        if self.rate_penalty not in ("episode", "step"):
            raise ValueError(f"training.loss.rate_penalty: must be episode or step, not '{self.rate_penalty}'")
        if not 0.0 <= self.warmup_fraction <= 0.99:
            raise ValueError("training.loss.warmup_fraction: must be in [0, 0.99]")


@dataclasses.dataclass
class AdamConfig:
    """`training.optimiser:` torch.optim.Adam with L2 weight decay (paper 2.3; torch defaults)."""

    lr: float = 1e-4
    beta1: float = 0.9
    beta2: float = 0.999
    eps: float = 1e-8
    weight_decay: float = 1e-6
    # lr until lr_decay_start_episode updates, then a half cosine to lr_final over
    # lr_decay_episodes updates (0 = constant), as AdamConfig::learning_rate in snn_config.hpp
    lr_decay_start_episode: int = 0
    lr_decay_episodes: int = 0
    lr_final: float = 1e-5

    def validate(self) -> None:
        if not self.lr > 0.0:
            raise ValueError("training.optimiser.lr: must be > 0")
        if self.lr_decay_start_episode < 0 or self.lr_decay_episodes < 0:
            raise ValueError("training.optimiser.lr_decay_start_episode/lr_decay_episodes: must be >= 0")
        if not self.lr_final > 0.0:
            raise ValueError("training.optimiser.lr_final: must be > 0")
        if self.lr_decay_episodes > 0 and self.lr_final > self.lr:
            raise ValueError("training.optimiser.lr_final: must be <= lr when the rate decays")

    def learning_rate(self, episodes_done: int) -> float:
        """The rate of the update after `episodes_done` updates."""
        if self.lr_decay_episodes == 0 or episodes_done <= self.lr_decay_start_episode:
            return self.lr
        t = min(1.0, (episodes_done - self.lr_decay_start_episode) / self.lr_decay_episodes)
        return self.lr_final + (self.lr - self.lr_final) * 0.5 * (1.0 + math.cos(math.pi * t))


@dataclasses.dataclass
class SnnTrainingConfig:
    """`training:` (snn_config.hpp SnnTrainingConfig)."""

    truncation_steps: int = 20  # paper Algorithm 1, line 12; 0 = never truncate
    loss: SnnLossConfig = dataclasses.field(default_factory=SnnLossConfig)
    optimiser: AdamConfig = dataclasses.field(default_factory=AdamConfig)

    @classmethod
    def from_mapping(cls, m: Mapping[str, Any], where: str = "training") -> "SnnTrainingConfig":
        cfg = cls()
        for key, value in m.items():
            if key == "truncation_steps":
                cfg.truncation_steps = int(value)
            elif key in ("loss", "optimiser"):
                sub = getattr(cfg, key)
                known = {f.name: f for f in dataclasses.fields(sub)}
                for k, v in (value or {}).items():
                    if k not in known:
                        raise ValueError(f"{where}.{key}.{k}: unknown key")
                    setattr(sub, k, _coerce(v, known[k], f"{where}.{key}.{k}"))
            else:
                raise ValueError(f"{where}.{key}: unknown key")
        cfg.loss.validate()
        cfg.optimiser.validate()
        return cfg


def load_config(path: Optional[str]) -> Tuple[SnnModelConfig, SnnTrainingConfig]:
    """(model, training) from a YAML file with `model:` / `training:` sections, either at the top
    level (a `spikeservo-snn --config` file) or under `snn:` (deploy/config/snn_learner.yaml), or a
    `model:` section alone (deploy/config/snn_inference.yaml). None: the defaults."""
    if path is None:
        return SnnModelConfig(), SnnTrainingConfig()
    import yaml  # PyYAML; only needed for config files

    with open(path, "r", encoding="utf-8") as f:
        root = yaml.safe_load(f) or {}
    section = root.get("snn", root) if isinstance(root, dict) else {}
    model = SnnModelConfig.from_mapping(section.get("model") or {}, "model")
    training = SnnTrainingConfig.from_mapping(section.get("training") or {}, "training")
    return model, training


def _coerce(value: Any, field: dataclasses.Field, where: str) -> Any:
    default = field.default if field.default is not dataclasses.MISSING else None
    try:
        if isinstance(default, bool):
            return bool(value)
        if isinstance(default, int):
            f = float(value)
            if f != int(f):
                raise ValueError
            return int(f)
        if isinstance(default, float):
            return float(value)
        if isinstance(default, tuple):
            vals = tuple(float(v) for v in value)
            if len(vals) != len(default):
                raise ValueError
            return vals
        return str(value)
    except (TypeError, ValueError):
        raise ValueError(f"{where}: cannot read {value!r} as {type(default).__name__}") from None


def _yaml_scalar_text(value: Any) -> str:
    """Numbers as yaml-cpp emits them into the C++ metadata: 10.0 -> "10", 1e-05 -> "1e-05"."""
    if isinstance(value, (tuple, list)):
        return "[" + ", ".join(_yaml_scalar_text(v) for v in value) + "]"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        text = repr(value)
        return text[:-2] if text.endswith(".0") else text
    return str(value)


# --------------------------------------------------------------------------------------------
# Elementwise pieces with the C++ arithmetic


def _f32(x: float) -> torch.Tensor:
    """A float32 0-d constant: the value the C++ gets from static_cast<float>(double)."""
    return torch.tensor(np.float32(x), dtype=torch.float32)


# Cephes' expf constants in Eigen 3.4's pexp_float (Eigen/src/Core/arch/Default/
# GenericPacketMathFunctions.h), evaluated without FMA (the project builds for x86-64 SSE2).
_EXP_HI = _f32(88.723)
_EXP_LO = _f32(-88.723)
_LOG2EF = _f32(1.44269504088896341)
_EXP_C1 = _f32(-0.693359375)
_EXP_C2 = _f32(2.12194440e-4)
_EXP_P = [_f32(c) for c in (1.9875691500e-4, 1.3981999507e-3, 8.3334519073e-3, 4.1665795894e-2, 1.6666665459e-1,
                            5.0000001201e-1)]
_HALF = _f32(0.5)
_ONE = _f32(1.0)


def _pow2i(k: torch.Tensor) -> torch.Tensor:
    """2^k from its bit pattern, for int32 k in [-126, 127]."""
    return torch.bitwise_left_shift(k + 127, 23).view(torch.float32)


def eigen_expf(x: torch.Tensor) -> torch.Tensor:
    """exp(x) for float32 as Eigen 3.4's vectorised float exp computes it (the C++ SiLU's exp).

    torch.exp is within an ulp of it, but an ulp in h can move a membrane potential across the
    threshold, so the replay comparison uses this. The scaling by 2^m is done in two exact factors,
    as the exported C module does (src/c_module_template.hpp)."""
    with torch.no_grad():
        xc = torch.maximum(torch.minimum(x, _EXP_HI), _EXP_LO)
        m = torch.floor(xc * _LOG2EF + _HALF)
        r = m * _EXP_C1 + xc
        r = m * _EXP_C2 + r
        r2 = r * r
        r3 = r2 * r
        p0, p1, p2, p3, p4, p5 = _EXP_P
        y = p0 * r + p1
        y1 = p3 * r + p4
        y2 = r + _ONE
        y = y * r + p2
        y1 = y1 * r + p5
        y = y * r3 + y1
        y = y * r2 + y2
        k = m.to(torch.int32)
        k1 = torch.div(k, 2, rounding_mode="trunc")
        y = y * _pow2i(k1) * _pow2i(k - k1)
        return torch.maximum(y, x)


class _EigenSilu(torch.autograd.Function):
    """SiLU y / (1 + exp(-y)) with eigen_expf; backward sigma (1 + y (1 - sigma)) (torch's
    silu_backward, as snn_bptt.cpp)."""

    @staticmethod
    def forward(ctx, y):  # type: ignore[override]
        e = eigen_expf(-y)
        ctx.save_for_backward(y, e)
        return y / (_ONE + e)

    @staticmethod
    def backward(ctx, grad):  # type: ignore[override]
        y, e = ctx.saved_tensors
        sig = _ONE / (_ONE + e)
        return grad * (sig * (_ONE + y * (_ONE - sig)))


class SuperSpike(torch.autograd.Function):
    """z = H(u) = 1 if u > 0 else 0 forward; dz/du = 1 / (alpha |u| + 1)^2 backward (Zenke & Ganguli
    2018, with alpha as corrected after Norse v1.1.0; lif.hpp superspike_surrogate)."""

    @staticmethod
    def forward(ctx, u, alpha):  # type: ignore[override]
        ctx.save_for_backward(u, alpha)
        return (u > 0).to(u.dtype)

    @staticmethod
    def backward(ctx, grad):  # type: ignore[override]
        u, alpha = ctx.saved_tensors
        d = alpha * u.abs() + _ONE
        return grad * (_ONE / (d * d)), None


def _affine_sequential(weight: torch.Tensor, bias: torch.Tensor, x: torch.Tensor) -> torch.Tensor:
    """W x + b with each output accumulated from the bias in increasing input order, one rounding per
    multiply and per add: forward_kernels.hpp affine(). (A matmul sums in another order; the last
    bits of the LIF input would differ.)"""
    acc = bias.expand(*x.shape[:-1], weight.shape[0])
    for j in range(weight.shape[1]):
        acc = acc + weight[:, j] * x[..., j : j + 1]
    return acc


def _sum_sequential(a: torch.Tensor) -> torch.Tensor:
    """sum over the last dimension in index order (a scalar float loop in the C++)."""
    s = a[..., 0]
    for r in range(1, a.shape[-1]):
        s = s + a[..., r]
    return s


def clamp_observation(obs: np.ndarray) -> np.ndarray:
    """The camera's rule, as snn_inference applies it to every observation (common/src/types.cpp
    clamp_observation): float32, a non-finite component becomes 0, the rest are clamped to the range."""
    o = np.asarray(obs, dtype=np.float32).copy()
    o[~np.isfinite(o)] = 0.0
    return np.minimum(np.maximum(o, OBS_LO), OBS_HI)


# --------------------------------------------------------------------------------------------
# The policy


class SnnState(NamedTuple):
    """What carries from one control step to the next: membrane potential v and synaptic current i
    ([..., neurons]) and the leaky output's stages ([..., stages, 3]; the last is the last command)."""

    v: torch.Tensor
    i: torch.Tensor
    output: torch.Tensor

    def detach(self) -> "SnnState":
        return SnnState(self.v.detach(), self.i.detach(), self.output.detach())


class SnnPolicy(torch.nn.Module):
    """The rate-decoded LIF policy, state_dict-compatible with the project's weights files.

    `forward(obs)` runs whole episodes ([T, 6] or [T, B, 6]) for training; `step(obs, state)` one
    control step for flying. Parameters are initialised as torch does by default (Linear:
    U(-1/sqrt(fan_in), 1/sqrt(fan_in)); LayerNorm: 1 and 0). The same seed does not give the C++
    `spikeservo-snn init` weights (another generator)."""

    def __init__(self, config: Optional[SnnModelConfig] = None):
        super().__init__()
        self.config = dataclasses.replace(config) if config is not None else SnnModelConfig()
        self.config.validate()
        c = self.config
        self.fc1 = torch.nn.Linear(OBS_DIM, c.proj_hidden)
        self.ln = torch.nn.LayerNorm(c.proj_hidden, eps=c.layer_norm_eps)  # parameters only; see _project
        self.fc2 = torch.nn.Linear(c.proj_hidden, c.neurons)
        self.readout = torch.nn.Linear(c.neurons, CMD_DIM)
        # Constants as the C++ forms them in float (lif.hpp LifConstants::from): a = fl(dt) * fl(tau_mem_inv)
        # = 0.0100000007, -b = fl(-dt) * fl(tau_syn_inv), each product rounded once.
        consts = {
            "lif_a": _f32(c.dt_s) * _f32(c.tau_mem_inv_per_s),
            "lif_neg_b": _f32(-c.dt_s) * _f32(c.tau_syn_inv_per_s),
            "v_th": _f32(c.v_th),
            "v_leak": _f32(c.v_leak),
            "v_reset": _f32(c.v_reset),
            "alpha": _f32(c.surrogate_alpha),
            "ln_eps": _f32(c.layer_norm_eps),
            "v_max": torch.tensor(np.asarray(c.v_max_mps, dtype=np.float32)),
            "decay": _f32(c.output_decay),
            "keep": _ONE - _f32(c.output_decay),  # (S(1) - decay), as leaky_output forms it
            "steps_f": _f32(c.internal_steps),
            "hidden_f": _f32(c.proj_hidden),
        }
        for name, value in consts.items():
            self.register_buffer(name, value, persistent=False)  # not in the state_dict

    # ---- pieces of one control step ----

    def _project(self, obs: torch.Tensor) -> torch.Tensor:
        """fc1 -> LayerNorm -> SiLU -> fc2: the LIF input current x ([..., neurons]).
        forward_kernels.hpp affine() and layer_norm_silu(), operation for operation."""
        a1 = _affine_sequential(self.fc1.weight, self.fc1.bias, obs)
        mean = _sum_sequential(a1) / self.hidden_f
        d = a1 - mean.unsqueeze(-1)
        var = _sum_sequential(d * d) / self.hidden_f
        inv_std = _ONE / torch.sqrt(var + self.ln_eps)
        y = (d * inv_std.unsqueeze(-1)) * self.ln.weight + self.ln.bias
        h = _EigenSilu.apply(y)
        return _affine_sequential(self.fc2.weight, self.fc2.bias, h)

    def _lif(self, x: torch.Tensor, v: torch.Tensor, i: torch.Tensor):
        """T internal steps of Norse's LIFCell feed-forward step with the same input x (lif.hpp
        lif_forward). Returns (rbar, spike count per row, v, i)."""
        a, neg_b, v_th, v_leak, v_reset = self.lif_a, self.lif_neg_b, self.v_th, self.v_leak, self.v_reset
        zsum = torch.zeros_like(x)
        for _ in range(self.config.internal_steps):
            i1 = i + x  # the input jumps into the current first
            vd = v + a * ((v_leak - v) + i1)  # the old v with the new current
            i = i1 + neg_b * i1  # Norse: di = -dt * tau_syn_inv * i1; i1 + di
            z = SuperSpike.apply(vd - v_th, self.alpha)
            v = (_ONE - z) * vd + z * v_reset  # z not detached: the gradient flows through the reset
            zsum = zsum + z
        rbar = zsum / self.steps_f
        return rbar, zsum.detach().sum(-1), v, i

    def _readout(self, rbar: torch.Tensor) -> torch.Tensor:
        """vmax * tanh(W_o rbar + b_o), summed in increasing neuron order (forward_kernels.hpp readout:
        a neuron with rate 0 adds nothing there; here it adds +-0, the same sum)."""
        u = self.readout.bias.expand(*rbar.shape[:-1], CMD_DIM)
        w = self.readout.weight
        for n in range(w.shape[1]):
            u = u + w[:, n] * rbar[..., n : n + 1]
        return self.v_max * torch.tanh(u)

    def _leaky(self, raw: torch.Tensor, output: torch.Tensor):
        """`output_stages` first-order low-passes in series (snn_policy.hpp leaky_output); decay 0
        passes raw through (the paper's readout)."""
        if self.config.output_decay == 0.0:
            return raw, output
        x = raw
        stages = []
        for k in range(self.config.output_stages):
            x = self.decay * output[..., k, :] + self.keep * x
            stages.append(x)
        return x, torch.stack(stages, dim=-2)

    # ---- public API ----

    def initial_state(self, batch_shape: Sequence[int] = ()) -> SnnState:
        """Episode start: v = v_leak, i = 0, output stages 0 (SnnPolicy::reset)."""
        c = self.config
        dev = self.fc1.weight.device
        v = torch.full((*batch_shape, c.neurons), float(self.v_leak), dtype=torch.float32, device=dev)
        i = torch.zeros((*batch_shape, c.neurons), dtype=torch.float32, device=dev)
        out = torch.zeros((*batch_shape, c.output_stages, CMD_DIM), dtype=torch.float32, device=dev)
        return SnnState(v, i, out)

    def start_state(self, obs: torch.Tensor) -> SnnState:
        """The state an episode whose first observation is obs [..., 6] starts from: the rest state
        (initial_state), run for `prime_steps` control steps on obs with the commands discarded
        (detail::prime in the C++). Computed without autograd: the C++ training pass takes the primed
        state as a constant of the graph."""
        state = self.initial_state(obs.shape[:-1])
        if self.config.prime_steps == 0:
            return state
        with torch.no_grad():
            x = self._project(obs)
            v, i, output = state
            for _ in range(self.config.prime_steps):
                rbar, _, v, i = self._lif(x, v, i)
                _, output = self._leaky(self._readout(rbar), output)
        return SnnState(v, i, output)

    def step(self, obs: torch.Tensor, state: Optional[SnnState] = None):
        """One control step from obs [..., 6] (float32); state None: the episode's first step, from
        start_state(obs). Returns (v_cmd [..., 3], state, spikes [...], rbar [..., neurons]). No clamping of the observation here (spikeservo-snn replay does none);
        SnnController clamps as snn_inference does. The command is clipped to model.command_limit_mps
        as SnnPolicy clips it (limit_command); forward(), the training pass, is not."""
        if state is None:
            state = self.start_state(obs)
        x = self._project(obs)
        rbar, spikes, v, i = self._lif(x, state.v, state.i)
        cmd, out = self._leaky(self._readout(rbar), state.output)
        limit = self.config.command_limit_mps
        if any(v > 0 for v in limit):
            bound = torch.tensor([v if v > 0 else math.inf for v in limit], dtype=cmd.dtype, device=cmd.device)
            cmd = torch.maximum(torch.minimum(cmd, bound), -bound)
        return cmd, SnnState(v, i, out), spikes, rbar

    def forward(self, obs: torch.Tensor, state: Optional[SnnState] = None, truncation_steps: int = 0):
        """A whole episode: obs [T, 6] or [T, B, 6] float32, from `state` (default: episode start,
        start_state(obs[0])).

        truncation_steps > 0 detaches the state entering control step t when t is a positive
        multiple of it (paper Algorithm 1, line 12; snn_bptt.cpp); the values are unchanged.
        Returns a dict: cmd [T, ..., 3], rbar [T, ..., neurons], spikes [T, ...] (per-step totals over
        all T internal steps), state (after the last step)."""
        if obs.dim() < 2 or obs.shape[-1] != OBS_DIM:
            raise ValueError(f"obs must be [T, {OBS_DIM}] or [T, B, {OBS_DIM}], got {list(obs.shape)}")
        steps = obs.shape[0]
        if state is None:
            state = self.start_state(obs[0])
        x_all = self._project(obs)  # the projection does not depend on the state: one pass for all steps
        v, i = state.v, state.i
        output = state.output
        rbars, spikes = [], []
        # Run the LIF recursion first, keeping the state at each truncation boundary for the leaky output.
        for t in range(steps):
            if truncation_steps > 0 and t > 0 and t % truncation_steps == 0:
                v, i = v.detach(), i.detach()
            rbar, s, v, i = self._lif(x_all[t], v, i)
            rbars.append(rbar)
            spikes.append(s)
        rbar_all = torch.stack(rbars)
        raw_all = self._readout(rbar_all)  # the readout is per step and stateless
        cmds = []
        for t in range(steps):
            if truncation_steps > 0 and t > 0 and t % truncation_steps == 0:
                output = output.detach()
            cmd, output = self._leaky(raw_all[t], output)
            cmds.append(cmd)
        return {
            "cmd": torch.stack(cmds),
            "rbar": rbar_all,
            "spikes": torch.stack(spikes),
            "state": SnnState(v, i, output),
        }

    @classmethod
    def from_safetensors(cls, path: str, expected: Optional[SnnModelConfig] = None) -> "SnnPolicy":
        """A policy from a weights file. Its model config is the file's `model.*` metadata; a file
        without (e.g. torch's save_file) gets `expected`, else the defaults. With both, they must
        agree, as snn_inference requires (snn_checkpoint.cpp resolve_model)."""
        tensors, metadata = load_safetensors(path, with_metadata=True)
        fmt = metadata.get("format")
        if fmt is not None and fmt not in (WEIGHTS_FORMAT, TRAINING_FORMAT):
            raise ValueError(f"{path}: not a weights file (__metadata__ format is \"{fmt}\")")
        cfg = SnnModelConfig.from_metadata(metadata)
        if cfg is not None and expected is not None:
            diff = expected.differences(cfg)
            if diff:
                raise ValueError(f"{path}: model config differs from the expected one (model.{diff}, expected vs file)")
        policy = cls(cfg or expected or SnnModelConfig())
        missing = [n for n in TENSOR_NAMES if n not in tensors]
        if missing:
            raise ValueError(f"{path}: missing tensor \"{missing[0]}\"")
        if fmt != TRAINING_FORMAT:
            extra = [n for n in tensors if n not in TENSOR_NAMES]
            if extra:
                raise ValueError(f"{path}: unexpected tensor \"{extra[0]}\"")
        policy.load_state_dict({n: tensors[n].float() for n in TENSOR_NAMES})
        return policy

    def save(self, path: str, metadata: Optional[Mapping[str, str]] = None) -> None:
        save_safetensors(self, path, metadata)


class SnnController:
    """A stateful `obs -> action` callable around an SnnPolicy, stepped one control step at a time as
    snn_inference does: observations are clamped (clamp_observation), the LIF state and the leaky
    output carry from call to call, and `reset()` starts a new episode.

    obs of shape (6,) gives an action (3,); obs (n, 6) gives (n, 3) with one state per row (one per
    sub-environment). If `info` with a "step" array is passed, rows whose step is 0 are reset
    first. Actions are float64, the float32 command widened exactly (as snn_inference publishes it)."""

    def __init__(self, policy: SnnPolicy):
        self.policy = policy.eval()
        self.state: Optional[SnnState] = None
        self._starting: Optional[np.ndarray] = None  # rows reset since their last step (to prime)
        self.last_spikes: Optional[np.ndarray] = None
        self.last_rate: Optional[np.ndarray] = None

    def reset(self, rows: Optional[Union[int, Sequence[int], np.ndarray]] = None) -> None:
        """Episode start for all rows (None) or for the given rows (indices or a boolean mask)."""
        if rows is None or self.state is None:
            self.state = None
            return
        idx = np.flatnonzero(rows) if np.asarray(rows).dtype == bool else np.atleast_1d(rows)
        self._starting[idx] = True  # their state is made from their next observation (start_state)

    def __call__(self, obs, info: Optional[Mapping[str, Any]] = None) -> np.ndarray:
        o = np.asarray(obs)
        single = o.ndim == 1
        o = clamp_observation(o.reshape(-1, OBS_DIM))
        if self.state is not None and self.state.v.shape[0] != o.shape[0]:
            self.state = None  # another number of environments: a new run
        if info is not None and self.state is not None and "step" in info:
            first = np.asarray(info["step"]).reshape(-1) == 0
            if first.any():
                self.reset(first)
        with torch.no_grad():
            obs_t = torch.from_numpy(o)
            if self.state is not None and self._starting.any():
                idx = torch.as_tensor(np.flatnonzero(self._starting), dtype=torch.long)
                for mine, new in zip(self.state, self.policy.start_state(obs_t[idx])):
                    mine[idx] = new
            cmd, self.state, spikes, rbar = self.policy.step(obs_t, self.state)
            self._starting = np.zeros(o.shape[0], dtype=bool)
        self.last_spikes = spikes.numpy().astype(np.int64)
        self.last_rate = (spikes / (self.policy.config.neurons * self.policy.config.internal_steps)).numpy()
        out = cmd.numpy().astype(np.float64)
        return out[0] if single else out


# --------------------------------------------------------------------------------------------
# Loss (docs/snn.md "Losses"; snn_bptt.cpp compute_loss)


def warmup_steps(loss: SnnLossConfig, episode_steps: int) -> int:
    """N_w = min(warmup_max_steps, floor(warmup_fraction * T_ep)), in double as the C++."""
    return min(int(loss.warmup_max_steps), int(math.floor(loss.warmup_fraction * float(episode_steps))))


def episode_loss(cmd: torch.Tensor, rbar: torch.Tensor, targets: torch.Tensor, loss: SnnLossConfig) -> Dict[str, torch.Tensor]:
    """The episode loss of one episode (cmd [T, 3], rbar [T, neurons], targets [T, 3]) or of a batch
    ([T, B, ...]: the mean of the episodes' losses).

    L_bc   = 1/(3|T|) sum_{t >= N_w} sum_j w_j (v_cmd - v_E)^2        (paper eq. 10)
    L_jerk = 1/(T_ep - 2) sum_{t=2}^{T_ep-1} |v_t - 2 v_{t-1} + v_{t-2}|^2 (eq. 11; 0 below 3 steps)
    L_rate = max(0, low - r)^2 + max(0, r - high)^2                    (eq. 12; r the mean rate over
             t >= N_w and neurons, or with rate_penalty "step" the mean over t of each step's penalty)
    L      = bc_weight L_bc + jerk_weight L_jerk + rate_weight L_rate
    """
    steps = cmd.shape[0]
    if targets.shape != cmd.shape:
        raise ValueError(f"targets {list(targets.shape)} do not match commands {list(cmd.shape)}")
    nw = warmup_steps(loss, steps)
    nt = steps - nw
    w = torch.tensor(np.asarray(loss.bc_axis_weights, dtype=np.float32))
    d = cmd[nw:] - targets[nw:]
    bc = (w * d * d).sum(dim=(0, -1)) / (3.0 * nt)
    if steps >= 3:
        j = cmd[2:] - 2.0 * cmd[1:-1] + cmd[:-2]
        jerk = (j * j).sum(dim=(0, -1)) / float(steps - 2)
    else:
        jerk = torch.zeros_like(bc)
    lo, hi = float(loss.rate_low), float(loss.rate_high)
    r_mean = rbar[nw:].mean(dim=(0, -1))
    if loss.rate_penalty == "step":
        r_t = rbar[nw:].mean(dim=-1)
        rate = (torch.relu(lo - r_t) ** 2 + torch.relu(r_t - hi) ** 2).mean(dim=0)
    else:
        rate = torch.relu(lo - r_mean) ** 2 + torch.relu(r_mean - hi) ** 2
    total = loss.bc_weight * bc + loss.jerk_weight * jerk + loss.rate_weight * rate
    return {"total": total.mean(), "bc": bc.mean(), "jerk": jerk.mean(), "rate": rate.mean(), "rbar": r_mean.mean(),
            "steps": steps, "warmup_steps": nw}


def make_optimiser(policy: SnnPolicy, cfg: AdamConfig) -> torch.optim.Adam:
    """torch.optim.Adam as the learner's (L2 weight decay, not AdamW; docs/snn.md "Adam"). Call
    schedule_learning_rate before each step when cfg decays the rate."""
    return torch.optim.Adam(policy.parameters(), lr=cfg.lr, betas=(cfg.beta1, cfg.beta2), eps=cfg.eps,
                            weight_decay=cfg.weight_decay)


def schedule_learning_rate(optimiser: torch.optim.Optimizer, cfg: AdamConfig) -> float:
    """Sets every group's lr to cfg's rate for the next update (counted from the optimiser's
    state, so a loaded optimiser state resumes the schedule) and returns it."""
    done = 0
    for state in optimiser.state.values():
        if "step" in state:
            done = int(state["step"])
            break
    lr = cfg.learning_rate(done)
    for group in optimiser.param_groups:
        group["lr"] = lr
    return lr


# --------------------------------------------------------------------------------------------
# safetensors, in pure Python (huggingface/safetensors "Format"; services/snn_core/src/safetensors.cpp)

_DTYPES = {
    "F32": (np.dtype("<f4"), torch.float32),
    "F64": (np.dtype("<f8"), torch.float64),
    "F16": (np.dtype("<f2"), torch.float16),
    "I64": (np.dtype("<i8"), torch.int64),
    "I32": (np.dtype("<i4"), torch.int32),
    "I16": (np.dtype("<i2"), torch.int16),
    "I8": (np.dtype("i1"), torch.int8),
    "U8": (np.dtype("u1"), torch.uint8),
    "BOOL": (np.dtype("?"), torch.bool),
}
_TORCH_TO_ST = {t: name for name, (_, t) in _DTYPES.items()}
_MAX_HEADER = 100_000_000  # the reference implementation's limit, as the C++ reader's


def save_safetensors(state_dict_or_module: Union[torch.nn.Module, Mapping[str, torch.Tensor]], path: str,
                     metadata: Optional[Mapping[str, str]] = None) -> None:
    """Writes tensors as a safetensors file, atomically (temporary file, fsync, rename).

    An SnnPolicy is written as the project's weights file: its eight tensors, `__metadata__` with
    format "spikeservo-snn-weights" and the model config as "model.<key>" strings (what
    `spikeservo-snn` and snn_inference check); `metadata` adds entries but never replaces those.
    Another module or a state_dict is written as given, with `metadata` alone (no metadata: a file
    the C++ reads with its expected model config, like one from safetensors.torch.save_file).

    Layout as the C++ and Rust writers: tensors in name order, contiguous, `__metadata__` first,
    compact JSON padded with spaces to a multiple of 8 bytes."""
    meta: Dict[str, str] = {}
    if isinstance(state_dict_or_module, SnnPolicy):
        tensors = state_dict_or_module.state_dict()
        for name, t in tensors.items():
            if not torch.isfinite(t).all():
                raise ValueError(f"{path}: tensor \"{name}\" holds a non-finite value (the C++ reader rejects it)")
        meta.update(metadata or {})
        meta.update(state_dict_or_module.config.to_metadata())
        meta["format"] = WEIGHTS_FORMAT
    else:
        tensors = (state_dict_or_module.state_dict() if isinstance(state_dict_or_module, torch.nn.Module)
                   else dict(state_dict_or_module))
        meta.update(metadata or {})
    for k, v in meta.items():
        if not isinstance(k, str) or not isinstance(v, str):
            raise TypeError(f"__metadata__ must map str to str, got {k!r}: {v!r}")

    header: Dict[str, Any] = OrderedDict()
    if meta:
        header["__metadata__"] = OrderedDict(sorted(meta.items()))
    blobs = []
    offset = 0
    for name in sorted(tensors):
        t = tensors[name]
        if not isinstance(t, torch.Tensor):
            t = torch.as_tensor(t)
        t = t.detach().cpu().contiguous()
        if t.dtype not in _TORCH_TO_ST:
            raise TypeError(f"tensor \"{name}\": dtype {t.dtype} is not supported here")
        st = _TORCH_TO_ST[t.dtype]
        data = t.numpy().astype(_DTYPES[st][0], copy=False).tobytes()
        header[name] = OrderedDict([("dtype", st), ("shape", list(t.shape)), ("data_offsets", [offset, offset + len(data)])])
        blobs.append(data)
        offset += len(data)
    text = json.dumps(header, separators=(",", ":"), ensure_ascii=False).encode("utf-8")
    text += b" " * ((8 - len(text) % 8) % 8)
    payload = struct.pack("<Q", len(text)) + text + b"".join(blobs)
    _write_atomic(path, payload)


def load_safetensors(path: str, with_metadata: bool = False):
    """Reads a safetensors file: an OrderedDict name -> tensor (in file order), and with
    `with_metadata` also the `__metadata__` dict. The checks are the C++ reader's: header length in
    range, a JSON object without duplicate keys, known dtypes, shapes matching data_offsets, and
    tensors covering the data section exactly (no gap, no overlap, nothing after)."""
    with open(path, "rb") as f:
        raw = f.read()
    if len(raw) < 8:
        raise ValueError(f"{path}: file is {len(raw)} bytes, shorter than the 8-byte header length")
    (n,) = struct.unpack("<Q", raw[:8])
    if n == 0 or n > _MAX_HEADER or n > len(raw) - 8:
        raise ValueError(f"{path}: header length {n} is 0, over 100 MB or beyond the {len(raw) - 8} bytes after it")
    text = raw[8 : 8 + n]
    if not text.startswith(b"{"):
        raise ValueError(f"{path}: header does not start with '{{'")

    def no_duplicates(pairs):
        seen = OrderedDict()
        for k, v in pairs:
            if k in seen:
                raise ValueError(f"{path}: header has the key \"{k}\" twice")
            seen[k] = v
        return seen

    try:
        header = json.loads(text.decode("utf-8"), object_pairs_hook=no_duplicates)
    except json.JSONDecodeError as e:
        raise ValueError(f"{path}: header is not valid JSON ({e})") from None
    if not isinstance(header, dict):
        raise ValueError(f"{path}: header is not a JSON object")
    data = memoryview(raw)[8 + n :]
    metadata = header.pop("__metadata__", None) or {}
    if not isinstance(metadata, dict) or not all(isinstance(v, str) for v in metadata.values()):
        raise ValueError(f"{path}: __metadata__ must be an object of strings")
    spans = []
    for name, e in header.items():
        if not isinstance(e, dict) or set(e) != {"dtype", "shape", "data_offsets"}:
            raise ValueError(f"{path}: tensor \"{name}\": entry must have exactly dtype, shape, data_offsets")
        if e["dtype"] not in _DTYPES:
            raise ValueError(f"{path}: tensor \"{name}\": unsupported dtype \"{e['dtype']}\"")
        begin, end = e["data_offsets"]
        numel = int(np.prod(e["shape"], dtype=np.int64)) if e["shape"] else 1
        if end < begin or end - begin != numel * _DTYPES[e["dtype"]][0].itemsize:
            raise ValueError(f"{path}: tensor \"{name}\": shape {e['shape']} does not match data_offsets [{begin}, {end}]")
        spans.append((begin, end, name))
    cursor = 0
    for begin, end, name in sorted(spans):
        if begin != cursor or end > len(data):
            raise ValueError(f"{path}: tensor \"{name}\": data_offsets [{begin}, {end}] leave a gap, overlap or run past the data")
        cursor = end
    if cursor != len(data):
        raise ValueError(f"{path}: {len(data) - cursor} bytes after the last tensor are not covered by any tensor")
    out: "OrderedDict[str, torch.Tensor]" = OrderedDict()
    for name, e in header.items():
        begin, end = e["data_offsets"]
        np_dtype, _ = _DTYPES[e["dtype"]]
        arr = np.frombuffer(data[begin:end], dtype=np_dtype).reshape(e["shape"]).astype(np_dtype.newbyteorder("="))
        out[name] = torch.from_numpy(arr.copy())
    return (out, dict(metadata)) if with_metadata else out


def _write_atomic(path: str, payload: bytes) -> None:
    directory = os.path.dirname(os.path.abspath(path))
    fd, tmp = tempfile.mkstemp(prefix="." + os.path.basename(path) + ".tmp.", dir=directory)
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(payload)
            f.flush()
            os.fsync(f.fileno())
        os.chmod(tmp, 0o644)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
    try:
        dfd = os.open(directory, os.O_RDONLY)
        try:
            os.fsync(dfd)
        finally:
            os.close(dfd)
    except OSError:
        pass
