"""The spikeservo Python module: the Gymnasium API contract, determinism and bit-identity with the
CLI, the vector environment's autoreset, bad input, the expert and the SNN from Python, the
evaluation of a Python policy, and a short PyTorch behavioural-cloning run whose weights the C++
flies identically. Run by ctest (python_module_test) with PYTHONPATH=build/python."""

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import spikeservo

BUILD = Path(os.environ.get("SPIKESERVO_BUILD_DIR", Path(__file__).resolve().parents[3] / "build"))
SOURCE = Path(os.environ.get("SPIKESERVO_SOURCE_DIR", Path(__file__).resolve().parents[3]))
CLI = BUILD / "bin" / "spikeservo"
SNN_CLI = BUILD / "bin" / "spikeservo-snn"
EXAMPLES = SOURCE / "examples" / "python"


def fly(env, actions, seed):
    obs, info = env.reset(seed=seed)
    out = [(obs, 0.0, False, False, info)]
    for a in actions:
        step = env.step(a)
        out.append(step)
        if step[2] or step[3]:
            break
    return out


def wobble(k):
    return np.array([0.3 * np.cos(0.05 * k), 0.2 * np.sin(0.07 * k), -0.1 if k < 30 else 0.15])


# --- the API contract ---------------------------------------------------------------------------

def test_reset_and_step_follow_the_gymnasium_signatures_and_spaces():
    env = spikeservo.VisualServoEnv(seed=1, set=["env:steps=20"])
    obs, info = env.reset()
    assert obs.shape == (6,) and obs.dtype == np.float32
    assert env.observation_space.shape == (6,) and env.action_space.shape == (3,)
    assert env.observation_space.contains(obs)
    np.testing.assert_allclose(env.action_space.high, [0.35, 0.35, 0.25], rtol=1e-6)
    for key in ("p_W", "v_W", "q_WB", "omega_B", "expert_action", "marker_visible", "outcome", "step", "seed"):
        assert key in info, key
    assert info["outcome"] == "running" and info["step"] == 0 and info["seed"] == 1
    a = env.action_space.sample()
    assert env.action_space.contains(a)
    obs, reward, terminated, truncated, info = env.step(a)
    assert isinstance(reward, float) and isinstance(terminated, bool) and isinstance(truncated, bool)
    assert info["step"] == 1
    np.testing.assert_allclose(info["applied_v_W"], a.astype(np.float64))
    assert reward == pytest.approx(-np.linalg.norm(info["p_W"] - env.target_W))


def test_an_episode_is_truncated_at_its_step_budget_and_then_needs_a_reset():
    env = spikeservo.VisualServoEnv(seed=2, camera=False, set=["env:steps=5"])
    steps = fly(env, [np.zeros(3)] * 10, seed=2)
    assert len(steps) == 6
    obs, reward, terminated, truncated, info = steps[-1]
    assert truncated and not terminated and info["outcome"] == "completed"
    assert np.isnan(info["expert_action"]).all()  # no label for the terminal State
    with pytest.raises(ValueError, match="call reset"):
        env.step(np.zeros(3))
    _, info = env.reset()
    assert info["seed"] == 3  # the next seed


def test_flying_into_the_floor_terminates_with_the_crash_penalty():
    env = spikeservo.VisualServoEnv(camera=False, set=["env:reward.crash_penalty=7"])
    env.reset(seed=4, options={"pose": [-1.0, 0.0, 0.3]})
    for _ in range(200):
        obs, reward, terminated, truncated, info = env.step(np.array([0.0, 0.0, -0.25]))
        if terminated or truncated:
            break
    assert terminated and info["crashed"] and info["outcome"] == "crashed"
    assert reward == pytest.approx(-np.linalg.norm(info["p_W"] - env.target_W) - 7.0)


def test_the_privileged_observation_is_the_state_relative_to_the_target():
    env = spikeservo.VisualServoEnv(camera=False, seed=5)
    obs, info = env.reset()
    assert obs.shape == (13,) and env.observation_space.shape == (13,)
    np.testing.assert_array_equal(obs[:3], (info["p_W"] - env.target_W).astype(np.float32))
    np.testing.assert_array_equal(obs[6:10], info["q_WB"].astype(np.float32))


def test_render_returns_the_camera_view_as_rgb_with_and_without_the_camera_in_the_loop():
    for camera in (True, False):
        env = spikeservo.VisualServoEnv(camera=camera, seed=6)
        env.reset()
        img = env.render()
        assert img.shape == (480, 640, 3) and img.dtype == np.uint8
        assert img.std() > 5  # a scene, not a blank frame


def test_the_expert_from_python_gives_the_environments_labels():
    env = spikeservo.VisualServoEnv(camera=False, seed=8, set=["env:steps=40"])
    expert = spikeservo.Expert()
    _, info = env.reset()
    for k in range(40):
        np.testing.assert_array_equal(expert.command(info), info["expert_action"])
        _, _, terminated, truncated, info = env.step(wobble(k))
        if terminated or truncated:
            break


def test_without_gymnasium_the_spaces_are_the_stand_in_with_the_same_attributes():
    env = spikeservo.VisualServoEnv(camera=False)
    space = env.action_space
    for attr in ("low", "high", "shape", "dtype", "sample"):
        assert hasattr(space, attr)
    if not spikeservo.HAVE_GYMNASIUM:
        assert isinstance(space, spikeservo.StandInBox)


# --- determinism and bit-identity with the CLI ----------------------------------------------------

def test_a_seed_and_an_action_sequence_give_the_same_episode_every_time():
    a = fly(spikeservo.VisualServoEnv(set=["env:steps=30"]), [wobble(k) for k in range(30)], seed=11)
    b = fly(spikeservo.VisualServoEnv(set=["env:steps=30"]), [wobble(k) for k in range(30)], seed=11)
    assert len(a) == len(b) == 31
    for x, y in zip(a, b):
        np.testing.assert_array_equal(x[0], y[0])
        np.testing.assert_array_equal(x[4]["p_W"], y[4]["p_W"])
        assert x[1] == y[1]


def test_the_states_are_bit_identical_to_the_in_process_cli_with_the_actions_as_external_source(tmp_path):
    steps, seed = 60, 21
    actions = [wobble(k) for k in range(steps)]
    with open(tmp_path / "a.csv", "w") as f:
        f.write("vx,vy,vz\n")
        for a in actions:
            f.write(",".join(repr(float(x)) for x in a) + "\n")
    subprocess.run([str(CLI), "episode", "--in-process", "--seed", str(seed), "--steps", str(steps), "--episode-id", "1",
                    "--actions", str(tmp_path / "a.csv"), "--record", str(tmp_path / "r.jsonl")],
                   check=True, capture_output=True)
    records = [json.loads(line) for line in open(tmp_path / "r.jsonl")]
    flown = fly(spikeservo.VisualServoEnv(set=[f"env:steps={steps}"]), actions, seed=seed)
    assert len(records) == len(flown) == steps + 1
    for rec, (_, _, _, _, info) in zip(records, flown):
        for key in ("p_W", "v_W", "q_WB", "omega_B", "applied_v_W"):
            assert info[key].tolist() == rec[key], (rec["step"], key)
        assert info["sim_time_s"] == rec["sim_time_s"]


# --- the vector environment -------------------------------------------------------------------------

def test_vector_env_steps_each_environment_as_its_own_single_environment():
    n, steps = 3, 25
    venv = spikeservo.VectorEnv(n, seed=30, camera=False, set=[f"env:steps={steps}"])
    obs, info = venv.reset()
    assert obs.shape == (n, 13) and obs.dtype == np.float32
    assert info["seed"].tolist() == [30, 31, 32]
    singles = [spikeservo.VisualServoEnv(camera=False, set=[f"env:steps={steps}"]) for _ in range(n)]
    single_obs = [e.reset(seed=30 + i)[0] for i, e in enumerate(singles)]
    for k in range(steps):
        actions = np.stack([wobble(k + i) for i in range(n)])
        obs, reward, terminated, truncated, info = venv.step(actions)
        for i, e in enumerate(singles):
            o, r, te, tr, inf = e.step(actions[i])
            np.testing.assert_array_equal(obs[i], o)
            assert reward[i] == r and terminated[i] == te and truncated[i] == tr
            np.testing.assert_array_equal(info["p_W"][i], inf["p_W"])


def test_vector_env_info_has_every_key_of_the_single_environments_info():
    _, single = spikeservo.VisualServoEnv(camera=False, seed=1).reset()
    _, batch = spikeservo.VectorEnv(2, camera=False, seed=1).reset()
    assert set(batch) == set(single)
    for key, value in single.items():
        assert len(batch[key]) == 2, key
        np.testing.assert_array_equal(np.asarray(batch[key][0]), np.asarray(value), err_msg=key)


def test_vector_env_next_step_autoreset_starts_the_next_seed_one_step_after_the_end():
    venv = spikeservo.VectorEnv(2, seed=40, camera=False, set=["env:steps=3"])
    venv.reset()
    a = np.zeros((2, 3))
    for _ in range(3):
        obs, reward, terminated, truncated, info = venv.step(a)
    assert truncated.all() and info["outcome"] == ["completed", "completed"]
    obs, reward, terminated, truncated, info = venv.step(np.full((2, 3), np.float32(0.1)))
    assert (reward == 0).all() and not terminated.any() and not truncated.any()
    assert info["step"].tolist() == [0, 0]
    assert info["seed"].tolist() == [42, 43]  # environment i's j-th seed: 40 + i + 2 j
    np.testing.assert_array_equal(info["applied_v_W"], 0.0)  # the action for the reset step is ignored


def test_vector_env_same_step_autoreset_returns_the_final_observation_and_info():
    venv = spikeservo.VectorEnv(1, seed=50, camera=False, set=["env:steps=2"], autoreset_mode="same_step")
    venv.reset()
    venv.step(np.zeros((1, 3)))
    obs, reward, terminated, truncated, info = venv.step(np.zeros((1, 3)))
    assert truncated[0] and info["_final_obs"][0] and info["_final_info"][0]
    assert info["step"][0] == 0 and info["seed"][0] == 51 and info["outcome"] == ["running"]  # the new episode
    assert not np.array_equal(info["final_obs"][0], obs[0])
    final = info["final_info"]
    assert final["step"][0] == 2 and final["seed"][0] == 50 and final["outcome"] == ["completed"]
    assert reward[0] == pytest.approx(-np.linalg.norm(final["p_W"][0] - venv.target_W))


def test_vector_env_disabled_autoreset_resets_only_the_masked_environments():
    venv = spikeservo.VectorEnv(2, seed=55, camera=False, set=["env:steps=2"], autoreset_mode="disabled")
    with pytest.raises(ValueError, match="call reset"):
        venv.step(np.zeros((2, 3)))  # never reset
    venv.reset()
    venv.step(np.zeros((2, 3)))
    _, _, _, truncated, _ = venv.step(np.zeros((2, 3)))
    assert truncated.all()
    with pytest.raises(ValueError, match="environment 0 has ended"):
        venv.step(np.zeros((2, 3)))
    obs, info = venv.reset(options={"reset_mask": np.array([True, False])})
    assert info["step"].tolist() == [0, 2] and info["seed"].tolist() == [57, 56]
    venv.reset(options={"reset_mask": np.array([False, True])})
    _, _, _, _, info = venv.step(np.zeros((2, 3)))
    assert info["step"].tolist() == [1, 1]
    with pytest.raises(ValueError, match=r"shape \(2,\)"):
        venv.reset(options={"reset_mask": np.array([True])})
    with pytest.raises(TypeError, match="array of bools"):
        venv.reset(options={"reset_mask": np.array([1, 0])})


def test_vector_env_results_do_not_depend_on_the_number_of_threads():
    runs = []
    for threads in (1, 2):
        venv = spikeservo.VectorEnv(2, threads=threads, seed=60, set=["env:steps=15"])
        obs, _ = venv.reset()
        trace = [obs]
        for k in range(20):
            obs, *_ = venv.step(np.stack([wobble(k), wobble(k + 5)]))
            trace.append(obs)
        runs.append(np.stack(trace))
    np.testing.assert_array_equal(runs[0], runs[1])


# --- bad input ------------------------------------------------------------------------------------

@pytest.mark.parametrize("action, error, message", [
    (np.zeros(2), ValueError, r"action must have shape \(3,\)"),
    (np.zeros((1, 3)), ValueError, "action must have shape"),
    (np.array([0.0, np.nan, 0.0]), ValueError, "action holds a non-finite value"),
    (np.array([0.0, np.inf, 0.0]), ValueError, "non-finite"),
    (np.array(["a", "b", "c"]), TypeError, "action must hold real numbers"),
    ("fast", TypeError, "action must hold real numbers"),
    (None, TypeError, "action"),
])
def test_a_bad_action_raises_and_the_environment_stays_usable(action, error, message):
    env = spikeservo.VisualServoEnv(camera=False, seed=70)
    env.reset()
    env.step(np.zeros(3))
    with pytest.raises(error, match=message):
        env.step(action)
    obs, reward, terminated, truncated, info = env.step(np.zeros(3))
    assert info["step"] == 2 and info["outcome"] == "running"


def test_bad_vector_actions_step_no_environment():
    venv = spikeservo.VectorEnv(2, camera=False, seed=71)
    venv.reset()
    bad = np.zeros((2, 3))
    bad[1, 2] = np.nan
    with pytest.raises(ValueError, match="non-finite"):
        venv.step(bad)
    with pytest.raises(ValueError, match=r"shape \(2, 3\)"):
        venv.step(np.zeros(3))
    _, _, _, _, info = venv.step(np.zeros((2, 3)))
    assert info["step"].tolist() == [1, 1]


@pytest.mark.parametrize("kwargs, error, message", [
    (dict(set=["physics:no_such_key=1"]), ValueError, "unknown key 'no_such_key'"),
    (dict(set=["env:reward.no_such=1"]), ValueError, "no_such"),
    (dict(set=["motors:x=1"]), ValueError, "'motors' is not a service"),
    (dict(set=["no colon"]), ValueError, "SERVICE:KEY=VALUE"),
    (dict(set="env:steps=3"), TypeError, "list of 'SERVICE:KEY=VALUE'"),
    (dict(camera="yes"), TypeError, "camera must be True or False"),
    (dict(seed=-1), ValueError, r"seed must be in \[0, 2\*\*64\)"),
    (dict(seed=2**64), ValueError, "seed must be in"),
    (dict(seed=1.5), TypeError, "seed must be an int"),
    (dict(config_dir="/nonexistent"), ValueError, "/nonexistent"),
])
def test_bad_settings_raise_with_a_message_naming_them(kwargs, error, message):
    with pytest.raises(error, match=message):
        spikeservo.VisualServoEnv(**kwargs)


def test_a_refused_reset_leaves_the_running_episode_and_the_seed_sequence_alone():
    env = spikeservo.VisualServoEnv(camera=False, seed=80)
    env.reset()
    env.step(np.zeros(3))
    with pytest.raises(ValueError, match="invalid episode request"):
        env.reset(seed=99, options={"pose": [100.0, 0.0, 1.0]})
    _, _, _, _, info = env.step(np.zeros(3))
    assert info["step"] == 2 and info["seed"] == 80
    _, info = env.reset()
    assert info["seed"] == 81


def test_a_second_thread_cannot_step_or_close_an_environment_in_use():
    import threading
    env = spikeservo.VisualServoEnv(seed=81)  # with the camera: a step takes long enough to overlap
    env.reset()
    errors = []
    stop = threading.Event()

    def hammer():
        while not stop.is_set():
            try:
                env.step(np.zeros(3))
            except ValueError as e:
                errors.append(str(e))

    threads = [threading.Thread(target=hammer) for _ in range(2)]
    for t in threads:
        t.start()
    for _ in range(200):
        try:
            env.close()
            break
        except ValueError as e:
            errors.append(str(e))
    stop.set()
    for t in threads:
        t.join()
    assert all("in use by another thread" in e or "closed" in e or "call reset" in e for e in errors), set(errors)
    if not env.closed:
        env.close()
    with pytest.raises(ValueError, match="closed"):
        env.step(np.zeros(3))


def test_expert_refuses_a_state_of_the_wrong_type_naming_the_key():
    expert = spikeservo.Expert()
    state = {"p_W": [0.0, 0.0, 1.0], "v_W": [0.0, 0.0, 0.0], "sim_time_s": 0.0, "step": "zero", "episode_id": 1}
    with pytest.raises(TypeError, match=r"state\['step'\]"):
        expert.command(state)
    with pytest.raises(ValueError, match="missing key 'v_W'"):
        expert.command({"p_W": [0, 0, 1]})


def test_a_closed_environment_refuses_every_call():
    env = spikeservo.VisualServoEnv(camera=False)
    env.reset(seed=1)
    env.close()
    assert env.closed
    for call in (lambda: env.reset(), lambda: env.step(np.zeros(3)), lambda: env.render()):
        with pytest.raises(ValueError, match="closed"):
            call()
    venv = spikeservo.VectorEnv(2, camera=False)
    venv.close()
    with pytest.raises(ValueError, match="closed"):
        venv.reset()


def test_bad_options_and_vector_arguments_are_refused():
    env = spikeservo.VisualServoEnv(camera=False)
    with pytest.raises(ValueError, match="unknown key"):
        env.reset(options={"speed": 1})
    with pytest.raises(ValueError, match="three numbers"):
        env.reset(options={"pose": [1, 2]})
    with pytest.raises(TypeError, match=r"options\['pose'\]"):
        env.reset(options={"pose": ["a", 1, 2]})
    with pytest.raises(ValueError, match="invalid episode request"):
        env.reset(options={"pose": [100.0, 0.0, 1.0]})  # outside the flight box: physics refuses it
    env.reset(seed=3)  # and stays usable
    with pytest.raises(ValueError, match="num_envs must be >= 1"):
        spikeservo.VectorEnv(0)
    with pytest.raises(ValueError, match="autoreset_mode"):
        spikeservo.VectorEnv(1, autoreset_mode="sometimes")


# --- the SNN from Python, the evaluation, and the PyTorch round trip -----------------------------------

def test_evaluate_policy_scores_a_policy_that_copies_the_expert_like_the_expert():
    target = spikeservo.VisualServoEnv(camera=False).target_W

    class Copy:
        """The expert, fed the state rebuilt from the privileged observation [p - p*, v, ...]."""

        def __init__(self):
            self.expert = spikeservo.Expert()
            self.k = 0

        def reset(self):
            self.k = 0
            self.expert.reset()

        def __call__(self, obs):
            state = {"p_W": obs[:3].astype(np.float64) + target, "v_W": obs[3:6].astype(np.float64),
                     "sim_time_s": 0.04 * self.k, "step": self.k, "episode_id": 1}
            self.k += 1
            return self.expert.command(state)

    summary = spikeservo.evaluate_policy(policy_factory=Copy, poses=2, steps=60, envs=1, camera=False)
    assert summary["snn"]["runs"] == 2 and summary["expert"]["runs"] == 2
    # the camera ran for the recording although the policy sees the state: nothing is missing
    assert all(r["missing_samples"] == 0 for r in summary["runs"])
    assert summary["expert"]["marker_lost_fraction"]["mean"] < 0.5
    assert summary["snn"]["success_rate"] == summary["expert"]["success_rate"]
    # float32 observations: the copy is close to the expert, not bit-equal
    assert summary["snn"]["final_error_m"]["mean"] == pytest.approx(summary["expert"]["final_error_m"]["mean"], abs=2e-3)
    table = spikeservo.summary_markdown(summary)
    assert "| runs | 2 | 2 |" in table


def command_limit(weights):
    """The weights file's model.command_limit_mps (no key: no clip), from its safetensors header."""
    with open(weights, "rb") as f:
        n = int.from_bytes(f.read(8), "little")
        meta = json.loads(f.read(n)).get("__metadata__", {})
    text = meta.get("model.command_limit_mps")
    return [float(v) for v in text.strip("[] ").split(",")] if text else [0.0, 0.0, 0.0]


def replay(weights, obs, tmp_path, name):
    """spikeservo-snn replay of `obs` (rows of q, dx, dy, s, gx, gy) from a fresh state. replay runs
    the training pass, so its vx, vy, vz are clipped here to the model's command limit, as the
    flown command is (docs/snn.md, "Command limit")."""
    with open(tmp_path / f"{name}.csv", "w") as f:
        f.write("q,dx,dy,s,gx,gy\n")
        for row in obs:
            f.write(",".join(repr(float(x)) for x in row) + "\n")
    subprocess.run([str(SNN_CLI), "replay", "--weights", str(weights), "--obs", str(tmp_path / f"{name}.csv"), "--out",
                    str(tmp_path / f"{name}_out.csv")], check=True, capture_output=True)
    out = np.genfromtxt(tmp_path / f"{name}_out.csv", delimiter=",", names=True)
    for axis, limit in zip(("vx", "vy", "vz"), command_limit(weights)):
        if limit > 0:
            out[axis] = np.clip(out[axis], -limit, limit)
    return out


def test_snn_policy_from_python_answers_as_the_inference_service_replays(tmp_path):
    weights = tmp_path / "w.safetensors"
    subprocess.run([str(SNN_CLI), "init", "--seed", "3", "--out", str(weights)], check=True, capture_output=True)
    rng = np.random.default_rng(0)
    obs = np.column_stack([rng.uniform(0, 1, 40), rng.uniform(-1, 1, (40, 2)), rng.uniform(0, 1, 40),
                           rng.uniform(-1, 1, (40, 2))]).astype(np.float32)
    replayed = replay(weights, obs, tmp_path, "random")
    policy = spikeservo.SnnPolicy(weights)
    for k, o in enumerate(obs):
        cmd = policy.step(o)
        assert policy.last_spike_count == int(replayed["spikes"][k]), k
        np.testing.assert_allclose(cmd, [replayed["vx"][k], replayed["vy"][k], replayed["vz"][k]], atol=1e-6)
    with pytest.raises(ValueError, match="no such file"):
        spikeservo.SnnPolicy(tmp_path / "missing.safetensors")
    # evaluated, an SNN's spike rates are scored as the evaluation scores snn_inference's telemetry
    summary = spikeservo.evaluate_policy(policy_factory=lambda: spikeservo.SnnPolicy(weights), poses=1, steps=60)
    assert summary["snn"]["mean_rate"]["n"] == 1
    assert 0.0 < summary["snn"]["mean_rate"]["mean"] < 1.0
    assert summary["runs"][1]["sops_per_step"] is not None


def test_a_short_pytorch_bc_run_writes_weights_the_cpp_flies_identically(tmp_path):
    pytest.importorskip("torch")
    weights = tmp_path / "bc.safetensors"
    run = subprocess.run([sys.executable, str(EXAMPLES / "train_bc.py"), "--episodes", "4", "--envs", "2", "--steps",
                          "40", "--seed", "5", "--out", str(weights)], capture_output=True, text=True)
    assert run.returncode == 0, run.stderr
    sys.path.insert(0, str(EXAMPLES))
    import spikeservo_torch as st
    torch_controller = st.SnnController(st.SnnPolicy.from_safetensors(str(weights)))
    cpp = spikeservo.SnnPolicy(weights)  # snn_inference's core
    env = spikeservo.VisualServoEnv(seed=9, set=["env:steps=80"])
    obs, info = env.reset()
    flown, torch_cmd, torch_spikes = [], [], []
    for _ in range(80):
        a_cpp = cpp.step(obs)
        a_torch = torch_controller(obs)
        assert cpp.last_spike_count == int(torch_controller.last_spikes[0])
        np.testing.assert_allclose(a_cpp, a_torch, atol=1e-4)
        flown.append(obs)
        torch_cmd.append(a_torch)
        torch_spikes.append(int(torch_controller.last_spikes[0]))
        obs, _, terminated, truncated, _ = env.step(a_cpp)
        if terminated or truncated:
            break
    # spikeservo-snn replay over the observations the policy flew: the same spikes and commands
    replayed = replay(weights, flown, tmp_path, "flown")
    assert replayed["spikes"].astype(int).tolist() == torch_spikes
    np.testing.assert_allclose(np.column_stack([replayed["vx"], replayed["vy"], replayed["vz"]]), np.array(torch_cmd),
                               atol=1e-4)
    # and deterministic: the same seed writes the same file
    again = tmp_path / "bc2.safetensors"
    subprocess.run([sys.executable, str(EXAMPLES / "train_bc.py"), "--episodes", "4", "--envs", "2", "--steps", "40",
                    "--seed", "5", "--out", str(again)], check=True, capture_output=True)
    assert weights.read_bytes() == again.read_bytes()
