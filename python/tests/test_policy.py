"""sensvla.Policy against the C++ Policy::act on the same observation."""
import numpy as np
import pytest
import torch

import sensvla
from sensvla import _native


@pytest.fixture(scope="module")
def policy(checkpoint):
    return sensvla.Policy.load(checkpoint)


@pytest.mark.parametrize("seed,cameras", [(1, True), (2, True), (3, False)])
def test_act_equals_the_cpp_call_bit_for_bit(policy, seed, cameras):
    obs = _native.testing.reference_observation(seed, history=10, points=500, cameras=cameras)
    got = policy.act(obs)
    want = _native.testing.reference_act(policy._native, seed, history=10, points=500, cameras=cameras)
    assert got.shape == (10, 6) and got.dtype == np.float32
    assert np.array_equal(got, want)
    assert np.isfinite(got).all()


def test_ablation_keywords_reach_the_model(policy):
    obs = _native.testing.reference_observation(4, history=10, points=100)
    masked = policy.act(obs, no_cam=True)
    assert np.array_equal(masked, _native.testing.reference_act(policy._native, 4, history=10, points=100,
                                                                no_cam=True))
    assert not np.array_equal(masked, policy.act(obs))


def test_torch_tensors_and_missing_cameras(policy):
    obs = _native.testing.reference_observation(5, history=10, points=100)
    as_torch = {k: (torch.from_numpy(v) if isinstance(v, np.ndarray) else v) for k, v in obs.items()}
    assert np.array_equal(policy.act(as_torch), policy.act(obs))
    no_views = dict(obs, front=None)
    del no_views["rear"]
    assert np.isfinite(policy.act(no_views)).all()


def test_act_batch_equals_single_calls(policy):
    rows = [_native.testing.reference_observation(s, history=10, points=50 + s) for s in (6, 7)]
    batch = {k: np.stack([r[k] for r in rows]) for k in ("front", "rear", "state", "history")}
    batch["points"] = [r["points"] for r in rows]
    batch["prompt"] = [r["prompt"] for r in rows]
    got = policy.act_batch(batch)
    assert got.shape == (2, 10, 6)
    for i, r in enumerate(rows):
        assert np.array_equal(got[i], policy.act(r))


def test_bad_input_is_a_value_error_with_one_line(policy, checkpoint, tmp_path):
    obs = _native.testing.reference_observation(1, history=10, points=10)
    cases = [
        ({k: v for k, v in obs.items() if k != "state"}, "observation: missing key 'state'"),
        (dict(obs, state=obs["state"].astype(np.float64)), "observation.state: expected dtype float32, got float64"),
        (dict(obs, points=np.zeros((4, 3), np.float32)), "observation.points: expected shape [N, 5], got [4, 3]"),
        (dict(obs, front=np.zeros((8, 8), np.uint8)), "observation.front: expected shape [N, N, 3], got [8, 8]"),
        (dict(obs, prompt=3), "observation.prompt: expected a str"),
        (dict(obs, extra=1), "observation: unknown key 'extra'"),
    ]
    for bad, message in cases:
        with pytest.raises(ValueError) as e:
            policy.act(bad)
        assert message in str(e.value) and "\n" not in str(e.value)
    with pytest.raises(ValueError, match="device 'tpu': expected cpu, cuda or cuda:N"):
        sensvla.Policy.load(checkpoint, device="tpu")
    with pytest.raises(ValueError, match="state.json"):
        sensvla.Policy.load(tmp_path / "nope")
