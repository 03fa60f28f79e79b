"""Action and observation spaces: gymnasium.spaces.Box when Gymnasium is importable, otherwise a
minimal stand-in with the attributes the environments' users read (low, high, shape, dtype,
sample(), contains()). Gymnasium is not a Debian package; install it yourself to get real Boxes."""

import numpy as np

try:  # pragma: no cover - depends on the machine
    import gymnasium as _gymnasium
    from gymnasium.spaces import Box as _GymBox
except ImportError:  # the stand-in
    _gymnasium = None
    _GymBox = None

HAVE_GYMNASIUM = _gymnasium is not None


class StandInBox:
    """A box [low, high] of float32 vectors, for machines without Gymnasium."""

    def __init__(self, low, high, dtype=np.float32, seed=None):
        self.dtype = np.dtype(dtype)
        self.low = np.asarray(low, dtype=self.dtype)
        self.high = np.asarray(high, dtype=self.dtype)
        if self.low.shape != self.high.shape:
            raise ValueError("low and high must have the same shape")
        self.shape = self.low.shape
        self._rng = np.random.default_rng(seed)

    def seed(self, seed=None):
        self._rng = np.random.default_rng(seed)
        return [seed]

    def sample(self):
        lo = np.where(np.isfinite(self.low), self.low, -1.0)
        hi = np.where(np.isfinite(self.high), self.high, 1.0)
        return self._rng.uniform(lo, hi).astype(self.dtype)

    def contains(self, x):
        x = np.asarray(x)
        return x.shape == self.shape and bool(np.all(x >= self.low) and np.all(x <= self.high))

    __contains__ = contains

    def __repr__(self):
        return f"StandInBox({self.low}, {self.high}, {self.shape}, {self.dtype})"


def box(low, high, dtype=np.float32):
    """gymnasium.spaces.Box(low, high, dtype) if Gymnasium is there, else StandInBox."""
    low = np.asarray(low, dtype=dtype)
    high = np.asarray(high, dtype=dtype)
    if _GymBox is not None:
        return _GymBox(low=low, high=high, dtype=dtype)
    return StandInBox(low, high, dtype)


def batch(space, n):
    """The space of n stacked samples of `space` (Gymnasium's batch_space for a Box)."""
    return box(np.broadcast_to(space.low, (n,) + space.shape), np.broadcast_to(space.high, (n,) + space.shape),
               space.dtype)
