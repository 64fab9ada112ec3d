"""sensvla.data.Dataset: the C++ loader's samples and tensors, from Python."""
import pickle

import pytest
import torch

import sensvla
from sensvla import _native
from sensvla.data import Dataset, collate

TENSOR_KEYS = ("images", "cameras_present", "state", "history", "history_keep", "history_present", "points",
               "actions")


@pytest.fixture(scope="module")
def dataset(recordings):
    return Dataset(recordings, "train")


def test_items_have_the_documented_shapes(dataset):
    assert len(dataset) > 20
    item = dataset[0]
    assert item["images"].dtype == torch.uint8 and item["images"].shape[0] == 2 and item["images"].shape[3] == 3
    assert item["state"].shape == (20,) and item["state"].dtype == torch.float32
    assert item["history"].shape == (10, 20) and item["history_keep"].shape == (10,)
    assert item["actions"].shape == (10, 6)
    assert item["points"].ndim == 2 and item["points"].shape[1] == 5 and item["points"].shape[0] > 0
    assert isinstance(item["prompt"], str) and isinstance(item["t0_ns"], int)
    assert dataset[-1]["t0_ns"] == dataset[len(dataset) - 1]["t0_ns"]


def test_tensors_are_the_ones_the_cpp_collate_made(dataset):
    item = dataset[3]
    ptrs = dataset.last_data_ptrs
    for key in TENSOR_KEYS:
        assert item[key].data_ptr() == ptrs[key], key


def test_samples_equal_the_cpp_loaders_for_the_same_indices(dataset):
    batches = _native.cpp_loader_batches(dataset._native, batch_size=1, workers=2, max_batches=6)
    assert len(batches) == 6
    for i, batch in enumerate(batches):
        item = dataset[i]
        for key in TENSOR_KEYS:
            want = batch[key] if key == "points" else batch[key][0]
            assert torch.equal(item[key], want), (i, key)
        assert item["t0_ns"] == batch["t0_ns"][0] and item["prompt"] == batch["prompt"][0]


def test_dataloader_with_two_workers_iterates_an_epoch(dataset):
    loader = torch.utils.data.DataLoader(dataset, batch_size=4, num_workers=2, collate_fn=collate)
    seen = []
    for batch in loader:
        assert batch["state"].shape[1] == 20
        assert batch["point_batch"].shape[0] == batch["points"].shape[0]
        seen.extend(batch["t0_ns"])
    assert seen == [dataset[i]["t0_ns"] for i in range(len(dataset))]


def test_pickles_by_arguments(dataset):
    again = pickle.loads(pickle.dumps(dataset))
    assert len(again) == len(dataset) and torch.equal(again[5]["state"], dataset[5]["state"])


def test_normalised_items_are_z_scores(recordings, dataset):
    z = Dataset(recordings, "train", normalize=True)
    assert not torch.equal(z[0]["state"], dataset[0]["state"])


def test_bad_input(recordings, tmp_path, dataset):
    with pytest.raises(ValueError, match="expected 0 <= index <"):
        dataset[len(dataset)]
    with pytest.raises(ValueError) as e:
        Dataset(tmp_path / "missing")
    assert "\n" not in str(e.value)
    with pytest.raises(ValueError, match="split"):
        Dataset(recordings, "everything")
    assert sensvla.data.Dataset is Dataset
