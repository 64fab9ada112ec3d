"""sensvla.data: the recordings of a dataset directory as a map-style
``torch.utils.data.Dataset``, and their export to LeRobot's format.

``Dataset(path, split="train")[i]`` is the split's i-th sample in
(sequence, t0) order, made by the C++ loader's own code (sample assembly,
transform pipeline, collate: src/data) and handed over as the tensors that
code made, not copies::

    images [2, H, W, 3] uint8 (front, rear)   cameras_present  bool
    state [20]   history [10, 20]   history_keep [10] bool   history_present bool
    points [N, 5] (lidar_front at t0)   actions [10, 6]
    prompt, task_group, sequence (str)   t0_ns (int)

Values are physical unless ``normalize=True`` (z-scores with the training
split's statistics, or those of ``stats`` = a norm_stats.json). Samples hold
a variable number of points, so a DataLoader with batch_size > 1 needs a
collate_fn that concatenates them (``collate`` here does, like the C++
loader: points stacked with a point_batch index).

The index is the C++ one (DIR/index/ cache), built once by the first
construction; workers of a DataLoader re-open it from the cache.
"""
import torch

from . import _native
from .lerobot import export_lerobot  # noqa: F401

__all__ = ["Dataset", "collate", "export_lerobot"]


class Dataset(torch.utils.data.Dataset):
    def __init__(self, path, split="train", *, normalize=False, stats=None, with_lidar=True, image_size=None):
        self._args = dict(path=str(path), split=split, normalize=normalize, stats=stats, with_lidar=with_lidar,
                          image_size=image_size)
        self._open()

    def _open(self):
        a = self._args
        width, height = a["image_size"] or (0, 0)
        self._native = _native.NativeDataset(a["path"], a["split"], a["normalize"], a["with_lidar"], int(width),
                                             int(height), str(a["stats"] or ""))

    # Pickled by arguments (spawned DataLoader workers re-open the cached index).
    def __getstate__(self):
        return self._args

    def __setstate__(self, args):
        self._args = args
        self._open()

    def __len__(self):
        return len(self._native)

    def __getitem__(self, index):
        if not isinstance(index, int):
            index = int(index)
        return self._native.get(index)

    def sequences(self):
        """Per recording: name, path, task_group and its number of kept samples (all splits)."""
        return self._native.sequences()

    @property
    def last_data_ptrs(self):
        """Data pointers of the tensors the C++ collate made for the last item (tests)."""
        return dict(self._native.last_data_ptrs)


def collate(samples):
    """Stack a list of Dataset items into a batch like the C++ loader's Batch."""
    out = {}
    for key in ("images", "cameras_present", "state", "history", "history_keep", "history_present", "actions"):
        out[key] = torch.stack([s[key] for s in samples])
    out["points"] = torch.cat([s["points"] for s in samples])
    out["point_batch"] = torch.cat(
        [torch.full((s["points"].shape[0],), i, dtype=torch.int64) for i, s in enumerate(samples)])
    for key in ("prompt", "task_group", "sequence", "t0_ns"):
        out[key] = [s[key] for s in samples]
    return out
