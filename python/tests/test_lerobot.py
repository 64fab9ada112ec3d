"""The LeRobot export read back against LeRobot's v3 layout and the recording.

lerobot itself does not install beside the project's pins (0.4.4, the newest
for Python 3.11, needs torch < 2.11, av < 16, huggingface-hub < 0.36), so
this validator checks what LeRobotDataset v3.0 reads: meta/info.json keys
and feature specs, the episodes/tasks/data parquet schemas, episode index
ranges and video timestamps, and decodes the MP4s with PyAV."""
import json
import subprocess
import sys

import av
import numpy as np
import pyarrow.parquet as pq
import pytest

from sensvla.data import Dataset, export_lerobot

INFO_KEYS = {"codebase_version", "robot_type", "total_episodes", "total_frames", "total_tasks", "chunks_size",
             "data_files_size_in_mb", "video_files_size_in_mb", "fps", "splits", "data_path", "video_path",
             "features"}
FRAME_COLUMNS = {"observation.state", "action", "timestamp", "frame_index", "episode_index", "index", "task_index"}
CAMERAS = ("front", "rear")


@pytest.fixture(scope="module")
def exported(recordings, tmp_path_factory):
    out = tmp_path_factory.mktemp("lerobot") / "ds"
    info = export_lerobot(recordings, out)
    return out, info


def test_info_follows_the_v3_layout(exported, recordings):
    out, info = exported
    on_disk = json.loads((out / "meta/info.json").read_text())
    assert on_disk == json.loads(json.dumps(info))
    assert INFO_KEYS <= set(on_disk) and on_disk["codebase_version"] == "v3.0" and on_disk["fps"] == 25
    feats = on_disk["features"]
    assert feats["observation.state"]["shape"] == [20] and len(feats["observation.state"]["names"]) == 20
    assert feats["action"]["shape"] == [6] and feats["action"]["dtype"] == "float32"
    for cam in CAMERAS:
        f = feats[f"observation.images.{cam}"]
        assert f["dtype"] == "video" and f["names"] == ["height", "width", "channels"]
        assert f["info"]["video.fps"] == 25
    train, val = Dataset(recordings, "train"), Dataset(recordings, "val")
    assert on_disk["total_frames"] == len(train) + len(val)
    stats = json.loads((out / "meta/stats.json").read_text())
    assert set(stats) == set(feats)
    assert np.asarray(stats["observation.images.front"]["mean"]).shape == (3, 1, 1)


def test_parquet_files_and_episode_ranges(exported, recordings):
    out, info = exported
    data = pq.read_table(out / info["data_path"].format(chunk_index=0, file_index=0))
    assert FRAME_COLUMNS <= set(data.column_names) and data.num_rows == info["total_frames"]
    state = np.asarray(data.column("observation.state").to_pylist(), np.float32)
    assert state.shape == (info["total_frames"], 20)
    assert data.column("index").to_pylist() == list(range(info["total_frames"]))
    episodes = pq.read_table(out / "meta/episodes/chunk-000/file-000.parquet").to_pylist()
    assert len(episodes) == info["total_episodes"]
    frame_index = data.column("frame_index").to_pylist()
    timestamps = data.column("timestamp").to_pylist()
    for e in episodes:
        lo, hi = e["dataset_from_index"], e["dataset_to_index"]
        assert hi - lo == e["length"] > 0
        assert frame_index[lo:hi] == list(range(e["length"]))
        assert np.allclose(np.diff(timestamps[lo:hi]), 1 / 25, atol=1e-4)
        for cam in CAMERAS:
            key = f"videos/observation.images.{cam}"
            assert e[f"{key}/to_timestamp"] - e[f"{key}/from_timestamp"] == pytest.approx(e["length"] / 25)
    tasks = pq.read_table(out / "meta/tasks.parquet")
    assert json.loads(tasks.schema.metadata[b"pandas"])["index_columns"] == ["__index_level_0__"]
    task_names = tasks.column("__index_level_0__").to_pylist()
    assert len(task_names) == info["total_tasks"] and tasks.column("task_index").to_pylist() == list(range(len(task_names)))
    # Values against the recording, through the C++ dataset.
    train = Dataset(recordings, "train", with_lidar=False)
    for i in (0, len(train) // 2, len(train) - 1):
        item = train[i]
        assert np.array_equal(state[i], item["state"].numpy())
        assert np.array_equal(np.asarray(data.column("action")[i].as_py(), np.float32), item["actions"][0].numpy())
        assert task_names[data.column("task_index")[i].as_py()] == item["prompt"]


def test_videos_decode_to_the_recorded_frames(exported, recordings):
    out, info = exported
    train = Dataset(recordings, "train", with_lidar=False)
    for v, cam in enumerate(CAMERAS):
        path = out / info["video_path"].format(video_key=f"observation.images.{cam}", chunk_index=0, file_index=0)
        with av.open(str(path)) as container:
            frames = [f.to_ndarray(format="rgb24") for f in container.decode(video=0)]
        assert len(frames) == info["total_frames"]
        h, w, _ = info["features"][f"observation.images.{cam}"]["shape"]
        assert frames[0].shape == (h, w, 3)
        for i in (0, len(train) - 1):
            want = train[i]["images"][v].numpy().astype(np.int16)
            assert np.abs(frames[i].astype(np.int16) - want).mean() < 6.0  # lossy h264, yuv420p


def test_cli_reports_bad_input_in_one_line(tmp_path):
    out = subprocess.run([sys.executable, "-m", "sensvla", "export-lerobot", "--data", str(tmp_path / "none"),
                          "--out", str(tmp_path / "o")], capture_output=True, text=True)
    assert out.returncode == 2
    assert out.stderr.startswith("sensvla: error: ") and out.stderr.count("\n") == 1
