"""Tests of the PyTorch examples: python3 -m pytest examples/python -q

The training and evaluation scripts are run against a small stand-in for the `spikeservo` module
(FakeVectorEnv below: the documented API, Gymnasium's next_step autoreset); check_replay runs
against the built spikeservo-snn when it exists.
"""

from __future__ import annotations

import dataclasses
import json
import struct
import os
import sys
import time
import types
from pathlib import Path

import numpy as np
import pytest
import torch

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

import check_replay  # noqa: E402
import evaluate_policy  # noqa: E402
import spikeservo_torch as st  # noqa: E402
import train_bc  # noqa: E402

RECORDED = HERE.parents[1] / "services" / "snn_core" / "test" / "data" / "onboard"
# ctest names its build directory; run by hand, the default one.
BUILD = Path(os.environ.get("SPIKESERVO_BUILD_DIR", HERE.parents[1] / "build"))
SNN_BIN = BUILD / "bin" / "spikeservo-snn"


# ---------------------------------------------------------------------------- safetensors


def test_policy_file_has_the_project_layout_and_reads_back(tmp_path):
    torch.manual_seed(3)
    p = st.SnnPolicy()
    f = tmp_path / "w.safetensors"
    st.save_safetensors(p, str(f), metadata={"run.note": "x", "format": "ignored"})
    raw = f.read_bytes()
    (n,) = struct.unpack("<Q", raw[:8])
    assert n % 8 == 0
    header = json.loads(raw[8 : 8 + n])
    assert list(header)[0] == "__metadata__"
    assert list(header)[1:] == sorted(st.TENSOR_NAMES)
    meta = header["__metadata__"]
    assert meta["format"] == st.WEIGHTS_FORMAT and meta["run.note"] == "x"
    assert meta["model.v_th"] == "0.3" and meta["model.layer_norm_eps"] == "1e-05"
    assert meta["model.v_max_mps"] == "[0.35, 0.35, 0.25]" and meta["model.neurons"] == "128"
    tensors, meta2 = st.load_safetensors(str(f), with_metadata=True)
    assert meta2 == meta
    for k, v in p.state_dict().items():
        assert torch.equal(tensors[k], v)
    q = st.SnnPolicy.from_safetensors(str(f))
    assert q.config == p.config


def test_plain_state_dict_is_written_without_metadata(tmp_path):
    f = tmp_path / "sd.safetensors"
    st.save_safetensors({"b": torch.arange(3, dtype=torch.float32), "a": torch.zeros(2, 2)}, str(f))
    t, meta = st.load_safetensors(str(f), with_metadata=True)
    assert meta == {} and list(t) == ["a", "b"]


def test_metadata_config_round_trip_and_old_files_without_output_decay():
    odd = st.SnnModelConfig(proj_hidden=21, neurons=37, output_decay=0.7, output_stages=2, v_max_mps=(0.3, 0.4, 0.2),
                            prime_steps=7)
    assert st.SnnModelConfig.from_metadata(odd.to_metadata()) == odd
    assert odd.to_metadata()["model.prime_steps"] == "7"
    meta = st.SnnModelConfig().to_metadata()
    assert "model.prime_steps" not in meta  # as the C++ writes an unprimed file
    with pytest.raises(ValueError, match="model.prime_steps"):
        st.SnnModelConfig(prime_steps=1001).validate()
    del meta["model.output_decay"]
    assert st.SnnModelConfig.from_metadata(meta).output_decay == 0.0  # as the C++ reader
    assert st.SnnModelConfig.from_metadata({"format": st.WEIGHTS_FORMAT}) is None


def test_reader_rejects_malformed_files(tmp_path):
    good = tmp_path / "g.safetensors"
    st.save_safetensors({"a": torch.ones(4)}, str(good))
    raw = good.read_bytes()
    cases = {
        "trunc": raw[:-4],
        "tail": raw + b"\0\0\0\0",
        "dup": None,
    }
    n = struct.unpack("<Q", raw[:8])[0]
    text = b'{"a":{"dtype":"F32","shape":[4],"data_offsets":[0,16]},"a":{"dtype":"F32","shape":[4],"data_offsets":[0,16]}}'
    cases["dup"] = struct.pack("<Q", len(text)) + text + raw[8 + n :]
    for name, blob in cases.items():
        f = tmp_path / f"{name}.safetensors"
        f.write_bytes(blob)
        with pytest.raises(ValueError):
            st.load_safetensors(str(f))


def test_from_safetensors_checks_the_expected_model(tmp_path):
    f = tmp_path / "w.safetensors"
    st.save_safetensors(st.SnnPolicy(st.SnnModelConfig(output_decay=0.0)), str(f))
    with pytest.raises(ValueError, match="output_decay"):
        st.SnnPolicy.from_safetensors(str(f), expected=st.SnnModelConfig())


@pytest.mark.skipif(not (RECORDED / "eval_weights.safetensors").exists(), reason="no recorded weights")
def test_cpp_weights_file_reads_and_saves_back_byte_identical(tmp_path):
    src = RECORDED / "eval_weights.safetensors"
    p = st.SnnPolicy.from_safetensors(str(src))
    assert p.config == st.SnnModelConfig()
    out = tmp_path / "again.safetensors"
    p.save(str(out))
    assert out.read_bytes() == src.read_bytes()


# ---------------------------------------------------------------------------- the policy


def test_constants_are_formed_as_the_cpp_forms_them():
    p = st.SnnPolicy()
    assert float(p.lif_a) == float(np.float32(0.001) * np.float32(10.0)) == 0.010000000707805157
    assert float(p.lif_neg_b) == float(np.float32(-0.001) * np.float32(5.0))


def test_eigen_exp_is_close_to_exp():
    x = torch.linspace(-20, 20, 100001, dtype=torch.float32)
    rel = ((st.eigen_expf(x).double() - torch.exp(x.double())) / torch.exp(x.double())).abs().max()
    assert rel < 3e-7


def test_single_neuron_spike_timing_matches_the_cpp_unit_test():
    # lif_test.cpp: constant input 10 from rest gives v_dec = 0.1, 0.2985, 0.5940175: the first
    # spike at the third internal step.
    for steps, expected in ((2, 0), (3, 1)):
        p = st.SnnPolicy(st.SnnModelConfig(internal_steps=steps))
        _, spikes, v, _ = p._lif(torch.full((1,), 10.0), torch.zeros(1), torch.zeros(1))
        assert int(spikes) == expected
    assert float(v) == 0.0  # reset to v_reset


def test_stepping_equals_the_episode_forward_and_reset_starts_over():
    torch.manual_seed(0)
    p = st.SnnPolicy()
    obs = check_replay.servo_observations(np.random.default_rng(0), 60)
    with torch.no_grad():
        ref = p(torch.from_numpy(obs))
    ctl = st.SnnController(p)
    cmds = np.array([ctl(o) for o in obs])
    assert np.array_equal(cmds, ref["cmd"].numpy().astype(np.float64))  # bit-identical
    ctl.reset()
    assert np.array_equal(ctl(obs[0]), cmds[0])
    # Batched rows are independent; info["step"] == 0 resets a row.
    ctl.reset()
    ctl(np.stack([obs[0], obs[0]]))
    out = ctl(np.stack([obs[1], obs[0]]), info={"step": np.array([1, 0])})
    assert np.array_equal(out[0], cmds[1]) and np.array_equal(out[1], cmds[0])


def test_a_primed_episode_flies_as_an_unprimed_one_after_its_first_observation_held_for_prime_steps():
    torch.manual_seed(4)
    primed = st.SnnPolicy(st.SnnModelConfig(output_decay=0.75, output_stages=3, prime_steps=40))
    rest = st.SnnPolicy(dataclasses.replace(primed.config, prime_steps=0))
    rest.load_state_dict(primed.state_dict())
    obs = torch.from_numpy(check_replay.servo_observations(np.random.default_rng(4), 30))
    held = torch.cat([obs[:1].expand(40, -1), obs])
    with torch.no_grad():
        want = rest(held)["cmd"][40:]
        got = primed(obs)["cmd"]
    assert torch.equal(got, want)  # bit for bit, as the C++ (snn_policy_test)
    assert not torch.equal(got[0], rest(obs)["cmd"][0])
    # The controller primes each row at its first step, and a row again after its reset, on that
    # row's own observation, while the other row carries on.
    ctl = st.SnnController(primed)
    o = obs.numpy()
    first = np.array([ctl(np.stack([o[t], o[t]])) for t in range(3)])
    assert np.array_equal(first[:, 0], got[:3].numpy().astype(np.float64))
    assert np.array_equal(first[:, 1], first[:, 0])
    out = ctl(np.stack([o[3], o[0]]), info={"step": np.array([3, 0])})
    assert np.array_equal(out[0], got[3].numpy().astype(np.float64))  # carried on
    assert np.array_equal(out[1], first[0, 0])  # primed again on its own first observation
    # The primed state is a constant for training (the C++ detaches it): it carries no graph.
    start = primed.start_state(obs[0])
    assert not any(t.requires_grad for t in start)
    assert rest.start_state(obs[0]).i.abs().max() == 0  # unprimed: the rest state


def test_a_command_limit_clips_the_flown_step_and_leaves_the_training_forward_alone():
    torch.manual_seed(3)
    cfg = st.SnnModelConfig(v_max_mps=(0.5, 0.5, 0.35), command_limit_mps=(0.05, 0.0, 0.02))
    p = st.SnnPolicy(cfg)
    with torch.no_grad():
        p.readout.weight.mul_(30.0)  # drive the readout past the limit
    obs = check_replay.servo_observations(np.random.default_rng(3), 60)
    with torch.no_grad():
        ref = p(torch.from_numpy(obs))["cmd"].numpy()  # training forward: unclipped
    ctl = st.SnnController(p)  # flies step(), as snn_inference flies SnnPolicy
    cmds = np.array([ctl(o) for o in obs])
    want = ref.copy()
    want[:, 0] = np.clip(ref[:, 0], -0.05, 0.05)
    want[:, 2] = np.clip(ref[:, 2], -0.02, 0.02)
    assert np.array_equal(cmds, want.astype(np.float64))
    assert np.any(np.abs(ref[:, 0]) > 0.05), "the test must drive the command past the limit"
    assert st.SnnModelConfig.from_metadata(cfg.to_metadata()) == cfg
    with pytest.raises(ValueError, match="command_limit_mps"):
        st.SnnModelConfig(command_limit_mps=(0.1, -1.0, 0.0)).validate()


def test_truncation_keeps_values_and_cuts_the_gradient():
    torch.manual_seed(1)
    p = st.SnnPolicy()
    obs = torch.from_numpy(check_replay.servo_observations(np.random.default_rng(1), 45))
    a = p(obs)
    b = p(obs, truncation_steps=20)
    assert torch.equal(a["cmd"], b["cmd"])
    obs_g = obs.clone().requires_grad_(False)
    x = p._project(obs_g).detach().requires_grad_(True)
    # Gradient of a late command w.r.t. an input current before the cut is exactly zero.
    v, i = p.initial_state().v, p.initial_state().i
    out = p.initial_state().output
    cmds = []
    for t in range(45):
        if t > 0 and t % 20 == 0:
            v, i, out = v.detach(), i.detach(), out.detach()
        rbar, _, v, i = p._lif(x[t], v, i)
        c, out = p._leaky(p._readout(rbar), out)
        cmds.append(c)
    cmds[44].sum().backward()
    assert float(x.grad[:40].abs().max()) == 0.0 and float(x.grad[40:].abs().max()) > 0.0


# ---------------------------------------------------------------------------- training


def synthetic_episode(rng, steps):
    obs = check_replay.servo_observations(rng, steps)
    return obs, check_replay.expert_labels(obs).astype(np.float64)


def test_train_episode_learns_a_synthetic_task_deterministically():
    training = st.SnnTrainingConfig()
    training.optimiser.lr = 3e-3

    def run():
        torch.manual_seed(5)
        p = st.SnnPolicy()
        opt = st.make_optimiser(p, training.optimiser)
        rng = np.random.default_rng(5)
        held = [synthetic_episode(np.random.default_rng(100 + k), 100) for k in range(3)]

        def held_bc():
            with torch.no_grad():
                return np.mean([float(st.episode_loss(p(torch.from_numpy(o))["cmd"], p(torch.from_numpy(o))["rbar"],
                                                      torch.from_numpy(y.astype(np.float32)), training.loss)["bc"])
                                for o, y in held])

        before = held_bc()
        t0 = time.perf_counter()
        for _ in range(40):
            obs, y = synthetic_episode(rng, 100)
            loss = train_bc.train_episode(p, opt, obs, y, training)
        dt = (time.perf_counter() - t0) / 40
        return before, held_bc(), p.state_dict(), loss, dt

    b1, a1, sd1, loss, dt = run()
    print(f"\ntrain_episode, 100-step episode: {dt * 1e3:.0f} ms per update; held-out L_bc {b1:.4f} -> {a1:.4f}")
    assert set(loss) >= {"total", "bc", "jerk", "rate", "rbar", "steps", "warmup_steps"}
    assert loss["steps"] == 100 and loss["warmup_steps"] == 30
    assert a1 < 0.5 * b1
    _, _, sd2, _, _ = run()
    assert all(torch.equal(sd1[k], sd2[k]) for k in sd1)


def test_schedule_learning_rate_gives_each_update_the_learners_rate_and_resumes_from_a_saved_state():
    cfg = st.AdamConfig(lr=1e-3, lr_decay_start_episode=2, lr_decay_episodes=4, lr_final=1e-4)
    assert st.AdamConfig(lr=1e-3).learning_rate(10**6) == 1e-3
    assert cfg.learning_rate(2) == 1e-3 and cfg.learning_rate(6) == pytest.approx(1e-4, abs=1e-18)
    assert cfg.learning_rate(4) == pytest.approx(0.55e-3, abs=1e-18) and cfg.learning_rate(99) == cfg.learning_rate(6)
    p = st.SnnPolicy()
    opt = st.make_optimiser(p, cfg)
    training = st.SnnTrainingConfig(optimiser=cfg)
    rng = np.random.default_rng(3)
    seen = []
    for _ in range(7):
        obs, y = synthetic_episode(rng, 20)
        train_bc.train_episode(p, opt, obs, y, training)
        seen.append(opt.param_groups[0]["lr"])
    assert seen == [cfg.learning_rate(k) for k in range(7)]
    # A fresh optimiser given the saved state continues the schedule.
    again = st.make_optimiser(p, cfg)
    again.load_state_dict(opt.state_dict())
    assert st.schedule_learning_rate(again, cfg) == cfg.learning_rate(7)
    with pytest.raises(ValueError, match="lr_final"):
        st.SnnTrainingConfig.from_mapping({"optimiser": {"lr": 1e-4, "lr_decay_episodes": 10, "lr_final": 1e-3}})


def test_train_episode_rejects_mismatched_arrays():
    p = st.SnnPolicy()
    opt = st.make_optimiser(p, st.AdamConfig())
    with pytest.raises(ValueError):
        train_bc.train_episode(p, opt, np.zeros((5, 6)), np.zeros((4, 3)), st.SnnTrainingConfig())


# ---------------------------------------------------------------------------- the scripts on a stand-in module


class FakeVectorEnv:
    """The documented VectorEnv API on a toy servo: the observation is a function of the position
    error, the expert a proportional law; terminated when close, truncated at `steps`; Gymnasium's
    next_step autoreset. As the real one, the terminal State's expert_action is NaN and a
    non-finite action in any row is refused."""

    made = []  # every instance, to look at what a script created

    def __init__(self, n, threads=None, camera=True, seed=None, config_dir=None, steps=600):
        FakeVectorEnv.made.append(self)
        self.n, self.steps = n, steps
        self.single_action_space = types.SimpleNamespace(high=np.array([0.35, 0.35, 0.25]))
        self.rng = np.random.default_rng(seed)
        self.p = np.zeros((n, 3))
        self.t = np.zeros(n, dtype=np.int64)
        self.pending = np.zeros(n, dtype=bool)
        self.calls = []

    def _reset_one(self, k, rng):
        self.p[k] = rng.uniform([-1.5, -0.5, -0.4], [-0.8, 0.5, 0.4])
        self.t[k] = 0

    def _obs(self):
        visible = np.abs(self.p[:, 1]) < 0.45
        o = np.stack([visible.astype(float), np.tanh(-self.p[:, 1]), np.tanh(self.p[:, 2]), 0.3 / (1 + np.abs(self.p[:, 0])),
                      np.zeros(self.n), np.zeros(self.n)], axis=1)
        return o.astype(np.float32), visible

    def _info(self, visible):
        expert = np.clip(-0.8 * self.p, -self.single_action_space.high, self.single_action_space.high)
        return {"expert_action": expert, "p_W": self.p.copy(), "v_W": np.zeros((self.n, 3)), "marker_visible": visible,
                "step": self.t.copy(), "outcome": ["running"] * self.n}

    def reset(self, seed=None):
        rngs = [np.random.default_rng(seed + k) if seed is not None else self.rng for k in range(self.n)]
        for k in range(self.n):
            self._reset_one(k, rngs[k])
        self.pending[:] = False
        o, vis = self._obs()
        return o, self._info(vis)

    def step(self, actions):
        actions = np.asarray(actions, dtype=np.float64)
        assert actions.shape == (self.n, 3)
        if not np.isfinite(actions).all():
            raise ValueError("actions hold a non-finite value; no environment stepped")
        self.calls.append(actions.copy())
        term = np.zeros(self.n, dtype=bool)
        trunc = np.zeros(self.n, dtype=bool)
        outcome = ["running"] * self.n
        for k in range(self.n):
            if self.pending[k]:
                self._reset_one(k, self.rng)
                self.pending[k] = False
                continue
            self.p[k] += 0.04 * actions[k]
            self.t[k] += 1
            if np.linalg.norm(self.p[k]) < 0.05 or self._ends(k):
                term[k], outcome[k] = True, "success"
            elif self.t[k] >= self.steps:
                trunc[k], outcome[k] = True, "timeout"
            self.pending[k] = term[k] or trunc[k]
        o, vis = self._obs()
        info = self._info(vis)
        info["expert_action"][term | trunc] = np.nan  # no step follows the terminal State
        info["outcome"] = outcome
        return o, np.zeros(self.n), term, trunc, info

    def _ends(self, k):
        return False


@pytest.fixture
def fake_spikeservo(monkeypatch):
    mod = types.ModuleType("spikeservo")
    mod.VectorEnv = FakeVectorEnv
    calls = {}

    def evaluate_policy(policy, poses=50, seed=1000, steps=600, envs=2, config_dir=None):
        venv = FakeVectorEnv(envs, seed=seed, steps=steps)
        obs, info = venv.reset(seed=seed)
        if hasattr(policy, "reset"):
            policy.reset()
        errors = []
        for _ in range(steps):
            a = np.asarray(policy(obs), dtype=np.float64).reshape(envs, 3)
            obs, _, term, trunc, info = venv.step(a)
            errors.append(float(np.linalg.norm(info["p_W"], axis=1).mean()))
        calls["policy"] = policy
        return {"snn": {"poses": poses, "final_error_m": errors[-1]}, "expert": {"poses": poses}}

    mod.evaluate_policy = evaluate_policy
    mod.summary_markdown = lambda s: "| | poses |\n|---|---|\n| snn | %d |" % s["snn"]["poses"]
    monkeypatch.setitem(sys.modules, "spikeservo", mod)
    return calls


def test_train_bc_runs_deterministically_and_writes_weights_the_cpp_reads(tmp_path, fake_spikeservo, capsys):
    outs = []
    for run in range(2):
        out = tmp_path / f"w{run}.safetensors"
        t0 = time.perf_counter()
        assert train_bc.main(["--episodes", "4", "--envs", "2", "--steps", "50", "--seed", "7", "--dagger", "0.5",
                              "--out", str(out)]) == 0
        dt = time.perf_counter() - t0
        outs.append(out.read_bytes())
    text = capsys.readouterr().out
    assert text.count("batch ") == 4 and "wrote" in text
    assert outs[0] == outs[1]
    print(f"\ntrain_bc --episodes 4 --envs 2 --steps 50 on the stand-in: {dt:.1f} s")  # reported, not judged
    # without --config the model is the one snn_inference runs, so the weights fly there
    deployed, _ = st.load_config(str(train_bc.inference_config(None)))
    p = st.SnnPolicy.from_safetensors(str(tmp_path / "w0.safetensors"), expected=deployed)
    _, meta = st.load_safetensors(str(tmp_path / "w0.safetensors"), with_metadata=True)
    assert meta["run.episodes_trained"] == "4" and meta["format"] == st.WEIGHTS_FORMAT
    assert p.config == deployed


def test_rollout_labels_pair_each_observation_with_the_expert_and_stop_at_the_episode_end():
    venv = FakeVectorEnv(2, seed=0, steps=30)
    ctl = st.SnnController(st.SnnPolicy())
    eps = train_bc.rollout_batch(venv, 0, 2, [False, False], ctl, seed=3, max_steps=30)
    for e in eps:
        obs, lab = e.arrays()
        assert 1 <= len(obs) <= 30 and lab.shape == (len(obs), 3)
        assert e.outcome in ("success", "timeout")
    # The expert flew: every applied action is the label recorded for that step.
    for k, e in enumerate(eps):
        _, lab = e.arrays()
        applied = np.array([c[k] for c in venv.calls[: len(lab)]])
        assert np.array_equal(applied, lab)


def test_evaluate_policy_flies_weights_and_callables(tmp_path, fake_spikeservo, capsys, monkeypatch):
    w = tmp_path / "w.safetensors"
    st.save_safetensors(st.SnnPolicy(), str(w))
    out = tmp_path / "s.json"
    assert evaluate_policy.main(["--weights", str(w), "--poses", "2", "--steps", "20", "--out", str(out)]) == 0
    assert json.loads(out.read_text())["snn"]["poses"] == 2
    assert isinstance(fake_spikeservo["policy"], st.SnnController)
    (tmp_path / "mypol.py").write_text("import numpy as np\ndef hover(obs):\n    return np.zeros((len(obs), 3))\n")
    monkeypatch.chdir(tmp_path)
    assert evaluate_policy.main(["--policy", "mypol:hover", "--steps", "5", "--out", str(out)]) == 0
    assert "| snn |" in capsys.readouterr().out


class FakeVectorEnvWithOverrides(FakeVectorEnv):
    """A VectorEnv that takes the episode length as an override, set=["env:steps=N"]."""

    def __init__(self, n, threads=None, config_dir=None, camera=True, seed=None, set=None):
        steps = int(next(s.split("=")[1] for s in set if s.startswith("env:steps="))) if set else 600
        super().__init__(n, seed=seed, steps=steps)


def test_train_bc_passes_the_episode_length_as_an_override_when_the_env_wants_it(tmp_path, fake_spikeservo, capsys):
    sys.modules["spikeservo"].VectorEnv = FakeVectorEnvWithOverrides
    assert train_bc.main(["--episodes", "2", "--envs", "2", "--steps", "7", "--out", str(tmp_path / "w.safetensors")]) == 0
    assert "batch 1/1" in capsys.readouterr().out
    venv = train_bc.make_vector_env(sys.modules["spikeservo"], 1, None, True, 0, None, 7)
    assert venv.steps == 7


# ---------------------------------------------------------------------------- curriculum and DAgger


LEARNER_YAML = HERE.parents[1] / "deploy" / "config" / "snn_learner.yaml"


def test_curriculum_is_the_cpp_learners_formula():
    # The values of snn_learner_test.cpp Curriculum.RampsLinearlyFromStartToEndSteps.
    c = train_bc.CurriculumConfig()
    assert (c.start_steps, c.end_steps, c.ramp_episodes) == (100, 600, 0)
    assert c.steps(0, 1000) == 100 and c.steps(999, 1000) == 600
    assert c.steps(333, 1000) == 100 + int(np.floor(333.0 * 500 / 999 + 0.5)) == 267
    lengths = [c.steps(i, 1000) for i in range(1000)]
    assert lengths == sorted(lengths)
    c.ramp_episodes = 11
    assert c.steps(5, 1000) == 350 and c.steps(10, 1000) == 600 and c.steps(500, 1000) == 600
    assert train_bc.CurriculumConfig().steps(0, 1) == 100 and train_bc.CurriculumConfig().steps(1, 1) == 600
    # The ramp spans the run's episodes (ramp_episodes 0), as with snn_learner --episodes 6.
    assert [train_bc.CurriculumConfig().steps(i, 6) for i in range(6)] == [100, 200, 300, 400, 500, 600]
    # std::lround: halves away from zero (2.5 -> 3, where Python's round() gives 2).
    assert train_bc.CurriculumConfig(2, 3, 3).steps(1, 10) == 3
    assert train_bc.CurriculumConfig(600, 100, 0).steps(1, 3) == 350  # a decreasing ramp too


def test_plan_config_reads_the_learners_sections_and_defaults_to_the_cpp_ones(tmp_path):
    c, d = train_bc.load_plan_config(str(LEARNER_YAML))
    assert c == train_bc.CurriculumConfig(100, 600, 0)
    assert d == train_bc.DaggerConfig(0.0, "episode", 0)
    assert train_bc.load_plan_config(None) == (train_bc.CurriculumConfig(), train_bc.DaggerConfig())
    f = tmp_path / "l.yaml"
    f.write_text("curriculum:\n  start_steps: 20\n  ramp_episodes: 4\ndagger:\n  beta: 1\n  mode: step\n"
                 "snn:\n  training:\n    truncation_steps: 10\n")
    c, d = train_bc.load_plan_config(str(f))
    assert c == train_bc.CurriculumConfig(20, 600, 4) and d == train_bc.DaggerConfig(1.0, "step", 0)
    f.write_text("model:\n  neurons: 16\n")  # a spikeservo-snn config: no plan, the defaults
    assert train_bc.load_plan_config(str(f)) == (train_bc.CurriculumConfig(), train_bc.DaggerConfig())
    for bad, match in (("curriculum:\n  start: 5\n", "unknown key 'curriculum.start'"),
                       ("curriculum:\n  end_steps: 0\n", "must be > 0"),
                       ("curriculum:\n  end_steps: 10.5\n", "integer"),
                       ("dagger:\n  beta: 1.5\n", "beta"),
                       ("dagger:\n  mode: sometimes\n", "mode")):
        f.write_text(bad)
        with pytest.raises(ValueError, match=match):
            train_bc.load_plan_config(str(f))


def test_command_line_overrides_the_configs_plan(tmp_path):
    f = tmp_path / "l.yaml"
    f.write_text("curriculum: {start_steps: 30, end_steps: 60, ramp_episodes: 2}\n"
                 "dagger: {beta: 0.25, mode: step, start_episode: 7}\n")
    plan = lambda *a: train_bc.resolve_plan(train_bc.parse_args(list(a)))  # noqa: E731
    assert plan() == (train_bc.CurriculumConfig(100, 600, 0), train_bc.DaggerConfig(0.0, "episode", 0))
    assert plan("--config", str(f)) == (train_bc.CurriculumConfig(30, 60, 2), train_bc.DaggerConfig(0.25, "step", 7))
    c, d = plan("--config", str(f), "--steps", "40", "--dagger", "0.5", "--dagger-from", "1", "--dagger-mode", "episode")
    assert c == train_bc.CurriculumConfig(40, 40, 0) and d == train_bc.DaggerConfig(0.5, "episode", 1)
    assert plan("--config", str(f), "--curriculum", "5:9")[0] == train_bc.CurriculumConfig(5, 9, 0)
    assert plan("--curriculum", "5:9:3")[0] == train_bc.CurriculumConfig(5, 9, 3)
    for bad in (["--steps", "4", "--curriculum", "5:9"], ["--curriculum", "5"], ["--curriculum", "0:9"],
                ["--dagger-from", "-1"], ["--dagger", "2"]):
        with pytest.raises(SystemExit):
            train_bc.parse_args(bad)


def test_dagger_plans_follow_beta_and_the_start_episode_and_never_change_the_lengths():
    c = train_bc.CurriculumConfig(10, 50, 0)
    rng = lambda: np.random.default_rng(3)  # noqa: E731
    always = train_bc.plan_episodes(6, c, train_bc.DaggerConfig(1.0, "episode", 4), rng())
    assert [p.steps for p in always] == [10, 18, 26, 34, 42, 50]
    assert [p.snn_steps for p in always] == [0, 0, 0, 0, 42, 50]
    never = train_bc.plan_episodes(6, c, train_bc.DaggerConfig(0.0, "episode", 0), rng())
    assert [p.steps for p in never] == [p.steps for p in always] and all(p.snn_steps == 0 for p in never)
    # One draw per episode whatever beta is: the same episodes fly under beta 0.3 from 0 and from 2.
    half = train_bc.plan_episodes(200, c, train_bc.DaggerConfig(0.3, "episode", 0), rng())
    later = train_bc.plan_episodes(200, c, train_bc.DaggerConfig(0.3, "episode", 2), rng())
    assert [p.snn_steps > 0 for p in half][2:] == [p.snn_steps > 0 for p in later][2:]
    assert 0.2 < np.mean([p.snn_steps > 0 for p in half]) < 0.4
    assert all(p.snn_steps in (0, p.steps) for p in half)
    steps = train_bc.plan_episodes(6, c, train_bc.DaggerConfig(0.5, "step", 2), rng())
    assert [p.snn_steps for p in steps][:2] == [0, 0]
    mixed = np.concatenate([p.schedule for p in steps[2:]])
    assert 0.3 < mixed.mean() < 0.7
    assert all(len(p.schedule) == p.steps for p in steps)


def test_train_bc_follows_the_configs_curriculum_and_dagger(tmp_path, fake_spikeservo, capsys):
    f = tmp_path / "l.yaml"
    f.write_text("curriculum: {start_steps: 10, end_steps: 30}\ndagger: {beta: 1, start_episode: 3}\n")
    FakeVectorEnv.made.clear()
    out = tmp_path / "w.safetensors"
    assert train_bc.main(["--episodes", "5", "--envs", "2", "--config", str(f), "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "curriculum 10 -> 30 steps over 5 episodes (100 control steps), DAgger beta 1 per episode from episode 3" in text
    # Episodes 0-4 plan 10, 15, 20, 25, 30 steps; the env is made with the longest, each is ended at its own.
    assert "episodes 1-2 flown by EE, steps 10+15, " in text and "completed,completed" in text
    assert "episodes 3-4 flown by ES, steps 20+25, " in text
    assert "episodes 5-5 flown by S, steps 30, " in text
    assert [v.steps for v in FakeVectorEnv.made] == [30]
    _, meta = st.load_safetensors(str(out), with_metadata=True)
    assert meta["run.plan"] == "seed 1, 5 episodes, curriculum 10->30 over 0, dagger beta 1 per episode from 3"
    assert meta["run.episodes_trained"] == "5"
    # The command line wins.
    assert train_bc.main(["--episodes", "2", "--envs", "2", "--config", str(f), "--curriculum", "6:8", "--dagger", "0",
                          "--out", str(out)]) == 0
    assert "flown by EE, steps 6+8, " in capsys.readouterr().out
    # Per-step DAgger mixes both drivers within an episode.
    assert train_bc.main(["--episodes", "1", "--envs", "1", "--steps", "40", "--dagger", "0.5", "--dagger-mode", "step",
                          "--out", str(out)]) == 0
    assert "flown by M, steps 40, " in capsys.readouterr().out


def test_per_step_schedules_fly_the_policy_exactly_where_they_say():
    venv = FakeVectorEnv(2, seed=0, steps=30)
    ctl = st.SnnController(st.SnnPolicy())
    sched = [np.arange(20) % 3 == 0, np.zeros(12, dtype=bool)]
    eps = train_bc.rollout_batch(venv, 0, 2, sched, ctl, seed=3, max_steps=[20, 12])
    assert [len(e.obs) for e in eps] == [20, 12] and [e.outcome for e in eps] == ["completed", "completed"]
    assert [e.driver for e in eps] == ["M", "E"] and eps[0].snn_steps == 7
    _, lab = eps[0].arrays()
    applied = np.array([c[0] for c in venv.calls[:20]])
    assert np.array_equal(applied[~sched[0]], lab[~sched[0]])
    assert not np.isclose(applied[sched[0]], lab[sched[0]]).all(axis=1).any()
    with pytest.raises(ValueError, match="schedule of 12 steps"):
        train_bc.rollout_batch(venv, 0, 2, sched[::-1], ctl, seed=3, max_steps=[20, 20])


class FakeVectorEnvEndingEarly(FakeVectorEnv):
    """Environment 0 crashes at its 3rd step; the others fly on."""

    def _ends(self, k):
        return k == 0 and self.t[k] == 3


def test_an_environment_that_ended_while_others_fly_gets_a_finite_action():
    venv = FakeVectorEnvEndingEarly(2, seed=0, steps=10)
    eps = train_bc.rollout_batch(venv, 0, 2, [False, True], st.SnnController(st.SnnPolicy()), seed=3, max_steps=10)
    assert [len(e.obs) for e in eps] == [3, 10] and eps[0].outcome == "success"
    assert all(np.isfinite(c).all() for c in venv.calls)


def test_evaluate_policy_gives_each_environment_its_own_controller_with_a_factory(tmp_path, monkeypatch, capsys):
    made = []
    mod = types.ModuleType("spikeservo")

    def fake_evaluate(policy=None, poses=50, seed=1000, steps=600, envs=1, config_dir=None, set=None, camera=True,
                        policy_factory=None):
        assert policy is None and policy_factory is not None
        pols = [policy_factory() for _ in range(envs)]
        made.extend(pols)
        venv = FakeVectorEnv(envs, seed=seed, steps=steps)
        obs, _ = venv.reset(seed=seed)
        for p in pols:
            p.reset()
        for _ in range(steps):
            a = np.stack([np.asarray(pols[k](obs[k])).reshape(-1) for k in range(envs)])
            assert a.shape == (envs, 3)
            obs, *_ = venv.step(a)
        return {"snn": {"poses": poses}, "expert": {"poses": poses}}

    mod.evaluate_policy = fake_evaluate
    mod.summary_markdown = lambda s: "table"
    monkeypatch.setitem(sys.modules, "spikeservo", mod)
    w = tmp_path / "w.safetensors"
    st.save_safetensors(st.SnnPolicy(), str(w))
    assert evaluate_policy.main(["--weights", str(w), "--envs", "2", "--steps", "5", "--out", str(tmp_path / "s.json")]) == 0
    assert len(made) == 2 and made[0] is not made[1] and made[0].state.v.shape == (1, 128)


# ---------------------------------------------------------------------------- against the C++


@pytest.mark.skipif(not SNN_BIN.exists() and "SPIKESERVO_BUILD_DIR" not in os.environ,
                    reason="build/bin/spikeservo-snn not built")
def test_check_replay_passes_against_the_built_cli(capsys):
    assert check_replay.main(["--snn", str(SNN_BIN), "--steps", "120"]) == 0
    assert "check_replay: PASS" in capsys.readouterr().out
