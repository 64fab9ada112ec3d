"""Shared helpers of the Python MCAP / ROS 2 reference scripts (mcap_read.py,
mcap_write.py, rosbags_read.py, rosbags_write.py), which the interop tests
tests/io/test_py_interop.cpp and tests/sim/test_sim_py_interop.cpp run:

- plain(): a decoded message of either library (mcap_ros2's SimpleNamespace
  classes, rosbags' dataclasses with numpy arrays) as plain JSON in the shape
  sensvla's to_json() and scripts/mcap/common.cjs give: nested objects by
  field name in definition order, uint8[] as arrays of numbers, NaN and
  infinities as null (what JSON.stringify and nlohmann::json write);
- with a digest threshold N, uint8[] fields longer than N become
  {"length": n, "sha256": hex} so that full-size images and clouds stay small
  (the C++ side applies the same rule to its own JSON);
- sample_messages(): deterministic messages of every SPEC §2 topic as plain
  dicts (the same dicts are the expected decoding);
- fail(): the one-line error and exit status 2 of every reference script.
"""

import hashlib
import math
import random
import sys

SPEC_TOPICS = [
    ("/sensors/lidar_front/points", "sensor_msgs/msg/PointCloud2"),
    ("/sensors/lidar_rear/points", "sensor_msgs/msg/PointCloud2"),
    ("/sensors/camera_front/image/compressed", "sensor_msgs/msg/CompressedImage"),
    ("/sensors/camera_rear/image/compressed", "sensor_msgs/msg/CompressedImage"),
    ("/sensors/camera_front/camera_info", "sensor_msgs/msg/CameraInfo"),
    ("/sensors/camera_rear/camera_info", "sensor_msgs/msg/CameraInfo"),
    ("/sensors/imu_front", "sensor_msgs/msg/Imu"),
    ("/sensors/imu_rear", "sensor_msgs/msg/Imu"),
    ("/sensors/imu_cab", "sensor_msgs/msg/Imu"),
    ("/vehicle/odom", "nav_msgs/msg/Odometry"),
    ("/vehicle/joints", "sensor_msgs/msg/JointState"),
    ("/vehicle/command", "sensvla_msgs/msg/LoaderCommand"),
    ("/tf_static", "tf2_msgs/msg/TFMessage"),
    ("/task/prompt", "std_msgs/msg/String"),
    ("/ground_truth/bev", "sensor_msgs/msg/Image"),
    ("/ground_truth/camera_front/labels", "sensor_msgs/msg/Image"),
    ("/ground_truth/events", "std_msgs/msg/String"),
]


def fail(script, error):
    print(f"{script}: {type(error).__name__}: {error}".replace("\n", " "), file=sys.stderr)
    sys.exit(2)


def digest(data, threshold):
    data = bytes(data)
    if threshold is not None and len(data) > threshold:
        return {"length": len(data), "sha256": hashlib.sha256(data).hexdigest()}
    return list(data)


def plain_number(x):
    if isinstance(x, float) and not math.isfinite(x):
        return None
    return x


def plain(value, fields_of, threshold=None):
    """fields_of(message) gives its field names in definition order."""
    if isinstance(value, (bytes, bytearray, memoryview)):
        return digest(value, threshold)
    if hasattr(value, "dtype") and hasattr(value, "tolist"):  # numpy array or scalar
        if getattr(value, "ndim", 0) == 1 and value.dtype.name == "uint8":
            return digest(value.tobytes(), threshold)
        return plain(value.tolist(), fields_of, threshold)
    if isinstance(value, (list, tuple)):
        return [plain(v, fields_of, threshold) for v in value]
    if isinstance(value, (bool, int, str)) or value is None:
        return value
    if isinstance(value, float):
        return plain_number(value)
    return {name: plain(getattr(value, name), fields_of, threshold) for name in fields_of(value)}


# ---------------------------------------------------------------- samples

class Samples:
    """Deterministic pseudo-random message contents (plain dicts)."""

    def __init__(self, seed):
        self.rng = random.Random(seed)

    def real(self):
        # Rounded to 1e-6 like write_reference.cjs, so the JSON stays short;
        # a few values are exactly representable specials.
        r = self.rng.random()
        if r < 0.03:
            return self.rng.choice([0.0, -0.0, 1.0, -1.0, 1e300, -5e-324])
        return round(self.rng.uniform(-100, 100), 6)

    def reals(self, n):
        return [self.real() for _ in range(n)]

    def text(self, n_max=9):
        alphabet = "abcdefghijklmnopqrstuvwxyz_/ äöü✓"
        return "".join(self.rng.choice(alphabet) for _ in range(self.rng.randint(0, n_max)))

    def header(self, t, frame):
        return {"stamp": {"sec": t // 1_000_000_000, "nanosec": t % 1_000_000_000}, "frame_id": frame}

    def vec(self):
        return {"x": self.real(), "y": self.real(), "z": self.real()}

    def quat(self):
        return {"x": self.real(), "y": self.real(), "z": self.real(), "w": self.real()}

    def bytes(self, n):
        return [self.rng.randrange(256) for _ in range(n)]

    def message(self, msgtype, t, i):
        if msgtype == "sensor_msgs/msg/PointCloud2":
            width = self.rng.randint(0, 12)
            fields = [{"name": n, "offset": 4 * k, "datatype": 7, "count": 1}
                      for k, n in enumerate(["x", "y", "z", "intensity", "t"])]
            fields.append({"name": "ring", "offset": 20, "datatype": 4, "count": 1})
            return {"header": self.header(t, "lidar"), "height": 1, "width": width, "fields": fields,
                    "is_bigendian": False, "point_step": 22, "row_step": 22 * width,
                    "data": self.bytes(22 * width), "is_dense": self.rng.random() < 0.5}
        if msgtype == "sensor_msgs/msg/CompressedImage":
            return {"header": self.header(t, "camera"), "format": "jpeg", "data": self.bytes(self.rng.randint(0, 70))}
        if msgtype == "sensor_msgs/msg/CameraInfo":
            return {"header": self.header(t, "camera"), "height": 480 + i, "width": 640 + i,
                    "distortion_model": "plumb_bob", "d": self.reals(self.rng.randint(0, 8)),
                    "k": self.reals(9), "r": self.reals(9), "p": self.reals(12),
                    "binning_x": self.rng.randint(0, 3), "binning_y": self.rng.randint(0, 3),
                    "roi": {"x_offset": self.rng.randint(0, 99), "y_offset": self.rng.randint(0, 99),
                            "height": self.rng.randint(0, 2**32 - 1), "width": self.rng.randint(0, 999),
                            "do_rectify": self.rng.random() < 0.5}}
        if msgtype == "sensor_msgs/msg/Imu":
            return {"header": self.header(t, "imu"), "orientation": self.quat(),
                    "orientation_covariance": self.reals(9), "angular_velocity": self.vec(),
                    "angular_velocity_covariance": self.reals(9), "linear_acceleration": self.vec(),
                    "linear_acceleration_covariance": self.reals(9)}
        if msgtype == "nav_msgs/msg/Odometry":
            return {"header": self.header(t, "odom"), "child_frame_id": "base_link",
                    "pose": {"pose": {"position": self.vec(), "orientation": self.quat()},
                             "covariance": self.reals(36)},
                    "twist": {"twist": {"linear": self.vec(), "angular": self.vec()}, "covariance": self.reals(36)}}
        if msgtype == "sensor_msgs/msg/JointState":
            n = self.rng.randint(0, 4)
            return {"header": self.header(t, ""), "name": [self.text() for _ in range(n)],
                    "position": self.reals(n), "velocity": self.reals(self.rng.randint(0, 4)),
                    "effort": self.reals(self.rng.randint(0, 4))}
        if msgtype == "sensvla_msgs/msg/LoaderCommand":
            return {"header": self.header(t, "base_link"), "vx": self.real(), "articulation": self.real(),
                    "boom_rate": self.real(), "bucket_rate": self.real()}
        if msgtype == "tf2_msgs/msg/TFMessage":
            return {"transforms": [{"header": self.header(t, "base_link"), "child_frame_id": self.text(),
                                    "transform": {"translation": self.vec(), "rotation": self.quat()}}
                                   for _ in range(self.rng.randint(0, 4))]}
        if msgtype == "std_msgs/msg/String":
            return {"data": self.text(40)}
        if msgtype == "sensor_msgs/msg/Image":
            height, width = self.rng.randint(0, 4), self.rng.randint(0, 5)
            return {"header": self.header(t, "lidar_front"), "height": height, "width": width,
                    "encoding": "rgb8", "is_bigendian": self.rng.randint(0, 1), "step": 3 * width,
                    "data": self.bytes(3 * width * height)}
        raise ValueError(f"no sample for {msgtype}")


def sample_messages(rounds, seed):
    """(topic, type, log_time, message) for `rounds` rounds over every SPEC
    topic: one round every 40 ms from 2023-11-14, topics 1 us apart (no ties).
    The times exceed 2^53; Python's json and nlohmann::json keep them exact."""
    s = Samples(seed)
    out = []
    for i in range(rounds):
        for k, (topic, msgtype) in enumerate(SPEC_TOPICS):
            t = 1_700_000_000_000_000_000 + i * 40_000_000 + k * 1000
            out.append((topic, msgtype, t, s.message(msgtype, t, i)))
    return out
