"""Export of a recordings directory as a LeRobot dataset, v3 layout
(LeRobotDataset codebase_version "v3.0"), so LeRobot's training scripts
read our data:

    meta/info.json                                  fps, features, paths, splits
    meta/stats.json                                 per-feature mean/std/min/max/count
    meta/tasks.parquet                              task (the prompt) -> task_index
    meta/episodes/chunk-000/file-000.parquet        one row per episode (= recording)
    data/chunk-000/file-000.parquet                 one row per frame
    videos/observation.images.{front,rear}/chunk-000/file-000.mp4

A frame is one kept sample of the C++ dataset (sensvla.data.Dataset, no
lidar): observation.state = s(t0) [20], action = the first step of the
expert chunk [6] (physical units, SPEC §1 order), task = the prompt active
at t0, the two camera frames. Frames are numbered consecutively within an
episode at the control rate (25 Hz: timestamp = frame_index / fps); ticks the
dataset discarded (SPEC §3 sync) are left out rather than padded, so an
episode's timeline closes over them. Episodes are the train split's
recordings, then the val split's (info.json "splits" gives the ranges).
Each camera stream is one MP4 of all episodes back to back, episode e at
[from_timestamp, to_timestamp). Files beyond chunk-000/file-000 are not
needed at our sizes (LeRobot starts a new file past 100 MB of parquet,
200 MB of video); export_lerobot raises past those sizes rather than write
what LeRobot would split.
"""
import json
import os

import numpy as np

from . import _native

CODEBASE_VERSION = "v3.0"
CAMERAS = ("front", "rear")


def _names():
    """State and action component names from the C++ statistics (SPEC §1)."""
    names = _native.component_names()
    return list(names["state"]), list(names["action"])


class _Video:
    """One camera's MP4, frames appended in order (PyAV, yuv420p)."""

    def __init__(self, path, fps, width, height, codec):
        import av

        os.makedirs(os.path.dirname(path), exist_ok=True)
        self.container = av.open(path, "w")
        self.stream = self.container.add_stream(codec, rate=fps)
        self.stream.width, self.stream.height = width, height
        self.stream.pix_fmt = "yuv420p"
        self.frames = 0
        self.codec = codec

    def add(self, rgb):
        import av

        frame = av.VideoFrame.from_ndarray(np.ascontiguousarray(rgb), format="rgb24")
        frame.pts = self.frames
        for packet in self.stream.encode(frame):
            self.container.mux(packet)
        self.frames += 1

    def close(self):
        for packet in self.stream.encode():
            self.container.mux(packet)
        self.container.close()


def _stats(values):
    a = np.asarray(values, dtype=np.float64)
    return {"mean": a.mean(0).tolist(), "std": a.std(0).tolist(), "min": a.min(0).tolist(),
            "max": a.max(0).tolist(), "count": [int(a.shape[0])]}


class _ImageStats:
    """Per-channel statistics of [0, 1] pixels, shaped [3, 1, 1] as LeRobot keeps them."""

    def __init__(self):
        self.n, self.sum, self.sq = 0, np.zeros(3), np.zeros(3)
        self.lo, self.hi = np.full(3, np.inf), np.full(3, -np.inf)

    def add(self, rgb):
        x = rgb.reshape(-1, 3).astype(np.float64) / 255.0
        self.n += x.shape[0]
        self.sum += x.sum(0)
        self.sq += (x * x).sum(0)
        self.lo, self.hi = np.minimum(self.lo, x.min(0)), np.maximum(self.hi, x.max(0))

    def result(self, frames):
        mean = self.sum / max(self.n, 1)
        std = np.sqrt(np.maximum(self.sq / max(self.n, 1) - mean * mean, 0))
        shape = lambda v: [[[float(c)]] for c in v]  # noqa: E731
        return {"mean": shape(mean), "std": shape(std), "min": shape(self.lo), "max": shape(self.hi),
                "count": [frames]}


def _features(fps, height, width, codec, state_names, action_names):
    feats = {"observation.state": {"dtype": "float32", "shape": [20], "names": state_names},
             "action": {"dtype": "float32", "shape": [6], "names": action_names}}
    for cam in CAMERAS:
        feats[f"observation.images.{cam}"] = {
            "dtype": "video", "shape": [height, width, 3], "names": ["height", "width", "channels"],
            "info": {"video.height": height, "video.width": width, "video.codec": codec,
                     "video.pix_fmt": "yuv420p", "video.is_depth_map": False, "video.fps": fps,
                     "video.channels": 3, "has_audio": False}}
    for key in ("timestamp",):
        feats[key] = {"dtype": "float32", "shape": [1], "names": None}
    for key in ("frame_index", "episode_index", "index", "task_index"):
        feats[key] = {"dtype": "int64", "shape": [1], "names": None}
    return feats


def _write_tasks(path, tasks):
    """meta/tasks.parquet as pandas writes LeRobot's DataFrame({"task_index"}, index=task)."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    pandas_meta = {"index_columns": ["__index_level_0__"], "column_indexes": [],
                   "columns": [{"name": "task_index", "field_name": "task_index", "pandas_type": "int64",
                                "numpy_type": "int64", "metadata": None},
                               {"name": None, "field_name": "__index_level_0__", "pandas_type": "unicode",
                                "numpy_type": "object", "metadata": None}],
                   "creator": {"library": "pyarrow", "version": pa.__version__}, "pandas_version": "2.2.3"}
    table = pa.table({"task_index": pa.array(range(len(tasks)), pa.int64()),
                      "__index_level_0__": pa.array(tasks, pa.string())})
    table = table.replace_schema_metadata({b"pandas": json.dumps(pandas_meta).encode()})
    pq.write_table(table, path)


def _frames(dataset):
    """(sequence, item) for every item of a sensvla.data.Dataset, in order."""
    for i in range(len(dataset)):
        item = dataset[i]
        yield item["sequence"], item


def export_lerobot(data, out, *, splits=("train", "val"), fps=25, vcodec="h264", robot_type="wheel_loader"):
    """Write the recordings of `data` (a dataset directory) as a LeRobot v3 dataset in `out`.

    Returns the info.json dict. ValueError for an unusable `data` or an existing `out`
    that is not empty.
    """
    import pyarrow as pa
    import pyarrow.parquet as pq

    from .data import Dataset

    out = str(out)
    if os.path.exists(out) and os.listdir(out):
        raise ValueError(f"export-lerobot --out {out}: expected a new or empty directory")
    state_names, action_names = _names()
    rows = {k: [] for k in ("observation.state", "action", "timestamp", "frame_index", "episode_index", "index",
                            "task_index")}
    episodes, tasks, task_of, videos, image_stats = [], [], {}, {}, {c: _ImageStats() for c in CAMERAS}
    split_ranges, size = {}, None
    for split in splits:
        first_episode = len(episodes)
        for sequence, item in _frames(Dataset(data, split, with_lidar=False)):
            if not episodes or episodes[-1]["name"] != sequence or episodes[-1]["split"] != split:
                episodes.append({"name": sequence, "split": split, "from": len(rows["index"]), "tasks": []})
            ep = episodes[-1]
            images = item["images"].numpy()
            if size is None:
                size = images.shape[1:3]
                if size[0] == 0:
                    raise ValueError(f"export-lerobot --data {data}: the recordings have no camera frames")
                for v, cam in enumerate(CAMERAS):
                    path = os.path.join(out, f"videos/observation.images.{cam}/chunk-000/file-000.mp4")
                    videos[cam] = _Video(path, fps, int(size[1]), int(size[0]), vcodec)
            prompt = item["prompt"]
            if prompt not in task_of:
                task_of[prompt] = len(tasks)
                tasks.append(prompt)
            if prompt not in ep["tasks"]:
                ep["tasks"].append(prompt)
            frame = len(rows["index"]) - ep["from"]
            rows["observation.state"].append(item["state"].numpy())
            rows["action"].append(item["actions"][0].numpy())
            rows["timestamp"].append(np.float32(frame / fps))
            rows["frame_index"].append(frame)
            rows["episode_index"].append(len(episodes) - 1)
            rows["index"].append(len(rows["index"]))
            rows["task_index"].append(task_of[prompt])
            for v, cam in enumerate(CAMERAS):
                videos[cam].add(images[v])
                if frame % 10 == 0:
                    image_stats[cam].add(images[v])
        split_ranges[split] = f"{first_episode}:{len(episodes)}"
    if not episodes:
        raise ValueError(f"export-lerobot --data {data}: no samples in splits {', '.join(splits)}")
    for video in videos.values():
        video.close()
    _write_data(out, rows)
    _write_episodes(out, episodes, len(rows["index"]), fps)
    _write_tasks(os.path.join(out, "meta/tasks.parquet"), tasks)
    stats = {"observation.state": _stats(rows["observation.state"]), "action": _stats(rows["action"])}
    for key in ("timestamp", "frame_index", "episode_index", "index", "task_index"):
        stats[key] = _stats(np.asarray(rows[key])[:, None])
    for cam in CAMERAS:
        stats[f"observation.images.{cam}"] = image_stats[cam].result(len(rows["index"]))
    info = {"codebase_version": CODEBASE_VERSION, "robot_type": robot_type, "total_episodes": len(episodes),
            "total_frames": len(rows["index"]), "total_tasks": len(tasks), "chunks_size": 1000,
            "data_files_size_in_mb": 100, "video_files_size_in_mb": 200, "fps": fps, "splits": split_ranges,
            "data_path": "data/chunk-{chunk_index:03d}/file-{file_index:03d}.parquet",
            "video_path": "videos/{video_key}/chunk-{chunk_index:03d}/file-{file_index:03d}.mp4",
            "features": _features(fps, int(size[0]), int(size[1]), vcodec, state_names, action_names)}
    with open(os.path.join(out, "meta/info.json"), "w") as f:
        json.dump(info, f, indent=2)
    with open(os.path.join(out, "meta/stats.json"), "w") as f:
        json.dump(stats, f, indent=2)
    _check_sizes(out)
    return info


def _write_data(out, rows):
    import pyarrow as pa
    import pyarrow.parquet as pq

    path = os.path.join(out, "data/chunk-000/file-000.parquet")
    os.makedirs(os.path.dirname(path), exist_ok=True)
    state = np.stack(rows["observation.state"]).astype(np.float32)
    action = np.stack(rows["action"]).astype(np.float32)
    table = pa.table({
        "observation.state": pa.FixedSizeListArray.from_arrays(pa.array(state.reshape(-1)), state.shape[1]),
        "action": pa.FixedSizeListArray.from_arrays(pa.array(action.reshape(-1)), action.shape[1]),
        "timestamp": pa.array(rows["timestamp"], pa.float32()),
        "frame_index": pa.array(rows["frame_index"], pa.int64()),
        "episode_index": pa.array(rows["episode_index"], pa.int64()),
        "index": pa.array(rows["index"], pa.int64()),
        "task_index": pa.array(rows["task_index"], pa.int64())})
    pq.write_table(table, path)


def _write_episodes(out, episodes, total, fps):
    import pyarrow as pa
    import pyarrow.parquet as pq

    path = os.path.join(out, "meta/episodes/chunk-000/file-000.parquet")
    os.makedirs(os.path.dirname(path), exist_ok=True)
    ends = [e["from"] for e in episodes[1:]] + [total]
    lengths = [end - e["from"] for e, end in zip(episodes, ends)]
    cols = {"episode_index": pa.array(range(len(episodes)), pa.int64()),
            "tasks": pa.array([e["tasks"] for e in episodes], pa.list_(pa.string())),
            "length": pa.array(lengths, pa.int64()),
            "data/chunk_index": pa.array([0] * len(episodes), pa.int64()),
            "data/file_index": pa.array([0] * len(episodes), pa.int64()),
            "dataset_from_index": pa.array([e["from"] for e in episodes], pa.int64()),
            "dataset_to_index": pa.array(ends, pa.int64())}
    for cam in CAMERAS:
        key = f"videos/observation.images.{cam}"
        cols[f"{key}/chunk_index"] = pa.array([0] * len(episodes), pa.int64())
        cols[f"{key}/file_index"] = pa.array([0] * len(episodes), pa.int64())
        cols[f"{key}/from_timestamp"] = pa.array([e["from"] / fps for e in episodes], pa.float64())
        cols[f"{key}/to_timestamp"] = pa.array([end / fps for end in ends], pa.float64())
    cols["meta/episodes/chunk_index"] = pa.array([0] * len(episodes), pa.int64())
    cols["meta/episodes/file_index"] = pa.array([0] * len(episodes), pa.int64())
    cols["sensvla/sequence"] = pa.array([e["name"] for e in episodes], pa.string())
    pq.write_table(pa.table(cols), path)


def _check_sizes(out):
    for sub, limit_mb in (("data", 100), ("videos", 200)):
        for root, _, files in os.walk(os.path.join(out, sub)):
            for name in files:
                mb = os.path.getsize(os.path.join(root, name)) / 2**20
                if mb > limit_mb:
                    raise ValueError(f"export-lerobot: {os.path.join(root, name)} is {mb:.0f} MB, over LeRobot's "
                                     f"{limit_mb} MB per file, which this exporter does not split")
