"""sensvla.sim.WheelLoaderEnv as a Gymnasium environment over sim::Session."""
import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import sensvla
import sensvla.sim
from sensvla.sim import WheelLoaderEnv


@pytest.mark.parametrize("scenario", ["loading", "driving"])
def test_check_env_passes(scenario):
    env = WheelLoaderEnv(scenario=scenario, seed=1, duration_s=20, render_mode="rgb_array")
    check_env(env, skip_render_check=False)
    obs, info = env.reset(seed=2)
    assert env.observation_space.contains(obs)
    frame = env.render()
    h, w, _ = obs["front"].shape
    assert frame.dtype == np.uint8 and frame.shape == (h, 2 * w + h, 3)
    assert obs["num_points"] > 0 and obs["front"].any()
    env.close()


def test_registered_and_deterministic_for_a_seed():
    env_a = gym.make("sensvla/WheelLoader-v0", scenario="loading", duration_s=20)
    env_b = WheelLoaderEnv(scenario="loading", duration_s=20)
    rng = np.random.default_rng(0)
    actions = [env_b.action_space.low + rng.random(4).astype(np.float32) * (env_b.action_space.high - env_b.action_space.low)
               for _ in range(30)]
    runs = []
    for env in (env_a, env_b, env_b):
        obs, _ = env.reset(seed=7)
        trace = [obs]
        for a in actions:
            obs, reward, terminated, truncated, info = env.step(a)
            trace.append(obs)
            if terminated or truncated:
                break
        runs.append(trace)
    for other in runs[1:]:
        assert len(other) == len(runs[0])
        for x, y in zip(runs[0], other):
            for key in ("front", "points", "state", "history"):
                assert np.array_equal(x[key], y[key]), key
            assert x["prompt"] == y["prompt"]
    obs_other, _ = env_b.reset(seed=8)
    assert not np.array_equal(obs_other["front"], runs[0][0]["front"])


def test_expert_actions_complete_a_loading_cycle():
    env = WheelLoaderEnv(scenario="loading", seed=3, duration_s=90)
    obs, info = env.reset()
    total, steps = 0.0, 0
    while True:
        obs, reward, terminated, truncated, info = env.step(info["expert"])
        total += reward
        steps += 1
        if terminated or truncated:
            break
    assert terminated and not truncated, info
    assert info["dumps_on_target"] == 1 and total > 0 and info["collisions"] == 0


def test_policy_acts_on_the_env_observation(checkpoint):
    env = WheelLoaderEnv(scenario="driving", seed=4, duration_s=20)
    obs, _ = env.reset()
    chunk = sensvla.Policy.load(checkpoint).act(env.policy_observation(obs))
    assert chunk.shape == (10, 6) and np.isfinite(chunk).all()


def test_bad_arguments_are_value_errors():
    with pytest.raises(ValueError, match="scenario"):
        WheelLoaderEnv(scenario="flying")
    with pytest.raises(ValueError, match="preset"):
        WheelLoaderEnv(preset="nope")
