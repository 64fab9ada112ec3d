"""sensvla.sim: the simulator from Python.

``simulate(out, sequences, seed=..., preset="demo", scenario="mixed",
duration_s=60, faults=True)`` records a dataset directory exactly as
``sensvla simulate`` does (one MCAP per sequence) and returns one result
dict per sequence.

``WheelLoaderEnv`` (registered as ``sensvla/WheelLoader-v0``) is one
simulated episode as a ``gymnasium.Env`` stepped at the control rate, 25 Hz
(src/sim/session.h). The observation is built from the messages the
sensors delivered by then, by the dataset's own assembly
(data::LiveRecording, policy::LiveObservationBuilder), so it is what a
recorded sample at that tick holds:

    front, rear  [H, W, 3] uint8 (zeros for a view that has not arrived)
    points       [max_points, 5] float32, lidar_front at t0, zero-padded
    num_points   int, rows of `points` that hold points (the newest sweeps' tail
                 is cut past max_points)
    state [20], history [L, 20] float32 (physical units), prompt str

The action is the machine's command, the four ``LoaderCommand`` fields
(vx m/s, articulation rad, boom_rate rad/s, bucket_rate rad/s), clipped to
the machine's range; the policy's 6-d chunk is a plan the runtime turns into
such commands (SPEC §10), so the command is what the simulator takes.
``info["expert"]`` is the scripted operator's command for the tick, so
``env.step(info["expert"])`` drives as the dataset's operator does.

Reward: loading, the m3 dumped on target at each dump; driving, the metres
of tunnel progress gained; minus 1 at each collision onset. ``terminated``:
the task is done (loading: `cycles` dumps on target; driving: the tunnel
exit) or a collision happened; ``truncated``: the episode's duration is
reached. ``info`` carries the SPEC §10 events of the tick (kind, t, JSON),
collisions, min_clearance_m, tunnel_progress_m, the machine pose and the
operator's phase.
"""
import json
import string

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from . import _native

__all__ = ["simulate", "WheelLoaderEnv"]


def simulate(out, sequences=1, *, seed=0, preset="demo", scenario="mixed", duration_s=60.0, faults=True, jobs=1):
    return _native.simulate(str(out), int(sequences), int(seed), preset, scenario, float(duration_s), bool(faults),
                            int(jobs))


class WheelLoaderEnv(gym.Env):
    metadata = {"render_modes": ["rgb_array"], "render_fps": 25}

    def __init__(self, scenario="loading", preset="demo", faults=False, seed=0, duration_s=60.0, cycles=1,
                 max_points=65536, with_lidar=True, render_mode=None):
        if scenario not in ("loading", "driving"):
            raise ValueError(f"WheelLoaderEnv scenario '{scenario}': expected loading or driving")
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"WheelLoaderEnv render_mode '{render_mode}': expected None or rgb_array")
        self.scenario, self.cycles, self.max_points = scenario, int(cycles), int(max_points)
        self.render_mode = render_mode
        self._native = _native.NativeEnv(scenario, preset, bool(faults), float(duration_s), bool(with_lidar))
        self._seed = int(seed)
        limits = _native.command_limits()
        self.action_space = spaces.Box(np.asarray(limits["low"], np.float32), np.asarray(limits["high"], np.float32),
                                       dtype=np.float32)
        raw, _ = self._native.reset(self._seed)  # shapes of the preset's views and the history
        h, w, _ = raw["front"].shape
        box = lambda shape: spaces.Box(-np.inf, np.inf, shape, np.float32)  # noqa: E731
        self.observation_space = spaces.Dict({
            "front": spaces.Box(0, 255, (h, w, 3), np.uint8),
            "rear": spaces.Box(0, 255, (h, w, 3), np.uint8),
            "points": box((self.max_points, 5)),
            "num_points": spaces.Discrete(self.max_points + 1),
            "state": box((20,)),
            "history": box(raw["history"].shape),
            "prompt": spaces.Text(max_length=256, charset=string.printable),
        })
        self._obs, self._raw = None, None

    def _observation(self, raw):
        n = min(raw["points"].shape[0], self.max_points)
        points = np.zeros((self.max_points, 5), np.float32)
        points[:n] = raw["points"][:n]
        return {"front": raw["front"], "rear": raw["rear"], "points": points, "num_points": n,
                "state": raw["state"], "history": raw["history"], "prompt": raw["prompt"]}

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        if seed is not None:
            self._seed = int(seed)
        self._raw, info = self._native.reset(self._seed)
        self._dumps, self._collisions, self._progress = 0, info["collisions"], info["tunnel_progress_m"]
        self._obs = self._observation(self._raw)
        return self._obs, self._info(info, [])

    def step(self, action):
        a = np.clip(np.asarray(action, np.float64).reshape(4), self.action_space.low, self.action_space.high)
        self._raw, info = self._native.step(*(float(v) for v in a))
        events = [(kind, t, json.loads(text)) for kind, t, text in info["events"]]
        reward, done = 0.0, False
        for kind, _, body in events:
            if kind == "dump" and body.get("on_target"):
                reward += float(body.get("m3", 0.0))
                self._dumps += 1
            if kind == "tunnel_exit":
                done = True
        if self.scenario == "driving":
            reward += info["tunnel_progress_m"] - self._progress
        self._progress = info["tunnel_progress_m"]
        collided = info["collisions"] > self._collisions
        reward -= float(info["collisions"] - self._collisions)
        self._collisions = info["collisions"]
        terminated = bool(done or collided or (self.scenario == "loading" and self._dumps >= self.cycles))
        truncated = bool(info["done"] and not terminated)
        self._obs = self._observation(self._raw)
        return self._obs, float(reward), terminated, truncated, self._info(info, events)

    def _info(self, info, events):
        out = dict(info)
        out["events"] = events
        out["expert"] = np.asarray(info["expert"], np.float32)
        out["dumps_on_target"] = getattr(self, "_dumps", 0)
        return out

    def policy_observation(self, obs=None):
        """The observation as sensvla.Policy.act takes it (points without the padding)."""
        obs = obs or self._obs
        return {"front": obs["front"], "rear": obs["rear"], "points": obs["points"][:obs["num_points"]],
                "state": obs["state"], "history": obs["history"], "prompt": obs["prompt"]}

    def render(self):
        if self.render_mode != "rgb_array" or self._obs is None:
            return None
        front, rear = self._obs["front"], self._obs["rear"]
        return np.concatenate([front, rear, _bev(self._obs, front.shape[0])], axis=1)


def _bev(obs, size, extent_m=40.0):
    """Top-down picture of the cloud, lidar_front at the centre, x up, `size` px square."""
    img = np.zeros((size, size, 3), np.uint8)
    p = obs["points"][:obs["num_points"]]
    if len(p):
        px = ((p[:, 1] / (2 * extent_m) + 0.5) * size).astype(np.int64)
        py = ((0.5 - p[:, 0] / (2 * extent_m)) * size).astype(np.int64)
        keep = (px >= 0) & (px < size) & (py >= 0) & (py < size)
        height = np.clip((p[keep, 2] + 2.0) / 6.0, 0, 1)
        img[py[keep], size - 1 - px[keep]] = np.stack([255 * height, 255 * (1 - height), np.full_like(height, 200)],
                                                      1).astype(np.uint8)
    img[size // 2 - 2:size // 2 + 2, size // 2 - 2:size // 2 + 2] = 255
    return img


gym.register(id="sensvla/WheelLoader-v0", entry_point="sensvla.sim:WheelLoaderEnv")
