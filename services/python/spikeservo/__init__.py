"""spikeservo from Python: the simulator (physics, the onboard camera and its features, the
privileged expert) as Gymnasium-style environments, stepped by the same C++ cores as the services,
plus the expert, the SNN policy as snn_inference flies it, and the evaluation's metrics.

    import spikeservo
    env = spikeservo.VisualServoEnv(seed=1)
    obs, info = env.reset()
    obs, reward, terminated, truncated, info = env.step(info["expert_action"])

docs/python.md describes the observation, the action, the reward, the episode rules and the
vector environment's autoreset."""

import json as _json

import numpy as np

from . import _core
from .spaces import HAVE_GYMNASIUM, StandInBox, batch as _batch, box as _box

__all__ = ["VisualServoEnv", "VectorEnv", "Expert", "SnnPolicy", "evaluate_policy", "summary_markdown",
           "HAVE_GYMNASIUM", "StandInBox", "OBS_NAMES", "STATE_OBS_NAMES"]

# The camera's observation o (docs/features.md) and the privileged state observation.
OBS_NAMES = ("q", "dx", "dy", "s", "gx", "gy")
STATE_OBS_NAMES = ("ex", "ey", "ez", "vx", "vy", "vz", "qw", "qx", "qy", "qz", "wx", "wy", "wz")
_OBS_LOW = np.array([0, -1, -1, 0, -1, -1], dtype=np.float32)
_OBS_HIGH = np.ones(6, dtype=np.float32)


def _setup(config_dir, camera, set, camera_in_loop=None):
    if not isinstance(camera, bool):
        raise TypeError(f"camera must be True or False, got {type(camera).__name__}")
    if set is None:
        set = []
    if isinstance(set, str) or not all(isinstance(s, str) for s in set):
        raise TypeError("set must be a list of 'SERVICE:KEY=VALUE' strings (e.g. ['env:reward.crash_penalty=5'])")
    return _core.load_setup(None if config_dir is None else str(config_dir), camera, list(set),
                            camera if camera_in_loop is None else camera_in_loop)


def _seed_arg(seed, name="seed"):
    if seed is None:
        return None
    if isinstance(seed, (bool, np.bool_)) or not isinstance(seed, (int, np.integer)):
        raise TypeError(f"{name} must be an int or None, got {type(seed).__name__}")
    if not 0 <= seed < 2**64:
        raise ValueError(f"{name} must be in [0, 2**64), got {seed}")
    return int(seed)


def _options(options, allowed):
    """The reset options as a dict, refusing a non-dict and any key but `allowed`."""
    if options is None:
        return {}
    if not isinstance(options, dict):
        raise TypeError(f"options must be a dict or None, got {type(options).__name__}")
    unknown = set(options) - {allowed}
    if unknown:
        raise ValueError(f"options: unknown key(s) {sorted(unknown)}; the only option is '{allowed}'")
    return options


def _spaces(setup):
    high = np.asarray(setup.action_high, dtype=np.float32)
    action = _box(-high, high)
    if setup.camera:
        obs = _box(_OBS_LOW, _OBS_HIGH)
    else:
        inf = np.full(13, np.inf, dtype=np.float32)
        obs = _box(-inf, inf)
    return obs, action


class VisualServoEnv:
    """One vehicle flying toward the marker; the caller is the EXTERNAL command source.

    config_dir: the services' config directory (default deploy/config, or $SPIKESERVO_CONFIG_DIR).
    camera: True: the observation is the camera's o = [q, dx, dy, s, gx, gy]; False: the
        privileged state [p_W - p*, v_W, q_WB (w, x, y, z), omega_B], without rendering.
    seed: the first episode's seed when reset() gets none.
    set: overrides 'SERVICE:KEY=VALUE' for physics, expert, camera, snn_inference, world and env
        (env: steps, action_v_max_mps, reward.distance_weight, reward.crash_penalty,
        reward.out_of_bounds_penalty).
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 25}
    render_mode = "rgb_array"

    def __init__(self, config_dir=None, camera=True, seed=None, set=None):
        self._setup = _setup(config_dir, camera, set)
        self._env = _core.Env(self._setup, _seed_arg(seed))
        self.observation_space, self.action_space = _spaces(self._setup)
        self.target_W = np.asarray(self._setup.target_W)
        self.max_episode_steps = self._setup.steps

    def reset(self, seed=None, options=None):
        """Starts an episode from the seeded pose (options={'pose': [x, y, z]} to choose it).
        Returns (obs, info)."""
        pose = _options(options, "pose").get("pose")
        if pose is not None:
            try:
                pose = [float(x) for x in np.asarray(pose, dtype=np.float64).reshape(-1)]
            except (TypeError, ValueError):
                raise TypeError(f"options['pose'] must be three numbers x, y, z [m], got {pose!r}") from None
        return self._env.reset(_seed_arg(seed), pose)

    def step(self, action):
        """Sends `action` (world-frame velocity [m/s], clipped to action_space) as this step's
        EXTERNAL command. Returns (obs, reward, terminated, truncated, info)."""
        return self._env.step(action)

    def render(self):
        """The onboard camera's view of the newest State, the detection drawn: H x W x 3 uint8 RGB."""
        return self._env.render()

    def close(self):
        self._env.close()

    @property
    def closed(self):
        return self._env.closed

    @property
    def unwrapped(self):
        return self

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


class VectorEnv:
    """n VisualServoEnv stepped together in C++ threads with the GIL released.

    num_envs: how many; threads: how many threads step them (default one per environment, at most
    the machine's cores); seed: environment i's first seed is seed + i, its j-th seed + i + j n.
    autoreset_mode: 'next_step' (Gymnasium's default: the step after an episode ended returns the
    new episode's first observation, reward 0, the action ignored), 'same_step' (the ending step
    returns the new episode's first observation; info['final_obs'] holds the last one where
    info['_final_obs'], and info['final_info'] its info) or 'disabled' (an ended environment stays
    ended until reset(options={'reset_mask': mask}) resets it).
    """

    def __init__(self, num_envs, threads=None, config_dir=None, camera=True, seed=None, set=None,
                 autoreset_mode="next_step"):
        if isinstance(num_envs, bool) or not isinstance(num_envs, (int, np.integer)):
            raise TypeError(f"num_envs must be an int, got {type(num_envs).__name__}")
        if num_envs < 1:
            raise ValueError(f"num_envs must be >= 1, got {num_envs}")
        if threads is not None and (isinstance(threads, bool) or not isinstance(threads, (int, np.integer))):
            raise TypeError(f"threads must be an int or None, got {type(threads).__name__}")
        if threads is not None and threads < 1:
            raise ValueError(f"threads must be >= 1, got {threads}")
        if not isinstance(autoreset_mode, str):
            raise TypeError("autoreset_mode must be 'next_step', 'same_step' or 'disabled'")
        self._setup = _setup(config_dir, camera, set)
        self._v = _core.VectorEnv(self._setup, int(num_envs), 0 if threads is None else int(threads),
                                  _seed_arg(seed), autoreset_mode)
        self.num_envs = int(num_envs)
        self.autoreset_mode = autoreset_mode
        self.metadata = {"autoreset_mode": _gym_autoreset_mode(autoreset_mode)}
        self.single_observation_space, self.single_action_space = _spaces(self._setup)
        self.observation_space = _batch(self.single_observation_space, self.num_envs)
        self.action_space = _batch(self.single_action_space, self.num_envs)
        self.target_W = np.asarray(self._setup.target_W)

    @property
    def threads(self):
        return self._v.threads

    def reset(self, seed=None, options=None):
        """Resets every environment (seed s: environment i flies s + i), or with
        options={'reset_mask': mask} only those where the (num_envs,) bool mask is true."""
        mask = _options(options, "reset_mask").get("reset_mask")
        return self._v.reset(_seed_arg(seed), mask)

    def step(self, actions):
        return self._v.step(actions)

    def close(self):
        self._v.close()

    @property
    def closed(self):
        return self._v.closed

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def _gym_autoreset_mode(mode):
    if HAVE_GYMNASIUM:
        try:
            from gymnasium.vector import AutoresetMode
            return {"next_step": AutoresetMode.NEXT_STEP, "same_step": AutoresetMode.SAME_STEP,
                    "disabled": AutoresetMode.DISABLED}.get(mode, mode)
        except ImportError:  # Gymnasium before 1.0
            pass
    return mode


class Expert:
    """The privileged PID expert (the expert service's core): command(info) is its command for the
    state in an environment's info (p_W, v_W, sim_time_s, step, episode_id), the same as
    info['expert_action'] when fed every state of an episode in order."""

    def __init__(self, config_dir=None, set=None):
        self._setup = _setup(config_dir, False, set)
        self._e = _core.Expert(self._setup)

    def command(self, state):
        if not isinstance(state, dict):
            raise TypeError(f"state must be a dict like an environment's info, got {type(state).__name__}")
        return self._e.command(state)

    def reset(self):
        self._e.reset()


class SnnPolicy:
    """A safetensors policy stepped exactly as snn_inference steps it (its core). reset() begins an
    episode; step(obs) returns the command [m/s]; last_spike_count and last_rate tell what the
    hidden layer did. __call__(obs) is step(obs), so it can fly an environment directly."""

    def __init__(self, weights, config_dir=None, set=None):
        self._setup = _setup(config_dir, True, set)
        self._p = _core.SnnPolicy(self._setup, str(weights))
        self.last_spike_count = 0
        self.last_rate = 0.0

    def reset(self):
        self._p.reset()

    def step(self, obs):
        command, self.last_spike_count, self.last_rate = self._p.step(obs)
        return command

    __call__ = step


def evaluate_policy(policy=None, poses=50, seed=1000, steps=600, envs=1, config_dir=None, set=None, camera=True,
                    policy_factory=None):
    """Flies `policy` (obs -> action) from the evaluation's held-out poses, the expert from the same
    poses, and scores both with `spikeservo evaluate`'s metrics. Returns its summary (a dict; the
    policy under `snn`, the expert under `expert`). A policy with `last_rate` (mean hidden spike
    rate of its last step) and `last_spike_count` attributes, as SnnPolicy has, gets the spike-rate
    metrics too.

    A stateful policy (an SNN) needs one instance per environment: pass policy_factory, a
    callable returning a fresh policy; its reset(), if it has one, is called at each run's start."""
    if (policy is None) == (policy_factory is None):
        raise ValueError("give exactly one of policy and policy_factory")
    if seed is None:
        raise TypeError("seed must be an int: the held-out poses are drawn from it (spikeservo evaluate --seed)")
    for name, v in (("poses", poses), ("steps", steps), ("envs", envs)):
        if isinstance(v, bool) or not isinstance(v, (int, np.integer)):
            raise TypeError(f"{name} must be an int, got {type(v).__name__}")
        if v < 1:
            raise ValueError(f"{name} must be >= 1, got {v}")
    # The camera runs in the loop even for a policy of the privileged state: the evaluation records
    # its features (marker visibility) for every run.
    setup = _setup(config_dir, camera, set, camera_in_loop=True)
    fleet = _core.VectorEnv(setup, int(envs), 0, 0, "disabled")
    policies = [policy_factory() for _ in range(int(envs))] if policy_factory is not None else [policy] * int(envs)

    def run_started(i):
        reset = getattr(policies[i], "reset", None)
        if callable(reset):
            reset()

    def act(ids, obs):
        actions = np.stack([np.asarray(policies[i](obs[k]), dtype=np.float64).reshape(-1) for k, i in enumerate(ids)])
        rates = np.full(len(ids), np.nan)
        spikes = np.zeros(len(ids))
        for k, i in enumerate(ids):  # an SNN's telemetry, if it keeps one (SnnPolicy, SnnController)
            rate = getattr(policies[i], "last_rate", None)
            count = getattr(policies[i], "last_spike_count", getattr(policies[i], "last_spikes", None))
            if rate is not None:
                rates[k] = float(np.asarray(rate, dtype=np.float64).reshape(-1)[0])
                spikes[k] = float(np.asarray(count if count is not None else 0).reshape(-1)[0])
        return actions, rates, spikes

    try:
        text = _core.evaluate_policy(fleet, int(poses), _seed_arg(seed), int(steps), act, run_started, setup.obs_dim)
    finally:
        fleet.close()
    return _json.loads(text)


def summary_markdown(summary):
    """The evaluation's table (as summary.md) for a summary from evaluate_policy()."""
    return _core.summary_markdown(_json.dumps(summary))
