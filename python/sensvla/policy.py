"""sensvla.Policy: the C++ policy::Policy (src/policy/policy.h).

An observation is a dict::

    front, rear   H x W x 3 uint8 (numpy or torch), or None / absent
    points        [N, 5] float32: x, y, z, intensity, time lag (s), lidar_front frame
    state         [20] float32, physical units, SPEC §1 order
    history       [L, 20] float32, the L states before t0, oldest first
    prompt        str

``act`` returns the [10, 6] action chunk (numpy float32, physical units);
``act_batch`` takes the same keys stacked on a leading axis (points as a list
of [N_b, 5] arrays, prompt as a list or one str) and returns [B, 10, 6]. The
ablation masks are keyword arguments: ``no_cam``, ``no_bev``,
``no_state_hist``. Bad input raises ValueError with the CLI's one-line
message, an internal failure RuntimeError.
"""
import numpy as np
import torch

from . import _native

_KEYS = ("front", "rear", "points", "state", "history", "prompt")


def _plain(value):
    """torch tensors as numpy (CPU, no copy when already there); lists stay lists."""
    if isinstance(value, torch.Tensor):
        return value.detach().cpu().numpy()
    if isinstance(value, (list, tuple)) and value and isinstance(value[0], torch.Tensor):
        return [v.detach().cpu().numpy() for v in value]
    return value


def _observation(observation):
    if not isinstance(observation, dict):
        raise ValueError(f"observation: expected a dict with keys {', '.join(_KEYS)}, got {type(observation).__name__}")
    unknown = sorted(set(observation) - set(_KEYS))
    if unknown:
        raise ValueError(f"observation: unknown key '{unknown[0]}' (expected {', '.join(_KEYS)})")
    return {k: _plain(v) for k, v in observation.items()}


class Policy:
    """A loaded checkpoint directory; one caller at a time (calls are serialised)."""

    def __init__(self, native):
        self._native = native

    @classmethod
    def load(cls, path, device="cpu"):
        return cls(_native.Policy.load(str(path), device))

    def act(self, observation, *, no_cam=False, no_bev=False, no_state_hist=False) -> np.ndarray:
        return self._native.act(_observation(observation), no_cam, no_bev, no_state_hist)

    def act_batch(self, observations, *, no_cam=False, no_bev=False, no_state_hist=False) -> np.ndarray:
        return self._native.act_batch(_observation(observations), no_cam, no_bev, no_state_hist)

    @property
    def uses_lidar(self) -> bool:
        return self._native.uses_lidar

    @property
    def history_length(self) -> int:
        return self._native.history_length

    def last_stage_ms(self):
        """Wall ms of each stage of the last act(): preprocess, vlm, history, bev, expert, postprocess."""
        return dict(self._native.last_stage_ms())
