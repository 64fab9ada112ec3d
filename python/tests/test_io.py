"""sensvla.io.read_mcap over a simulated recording."""
import pytest

from sensvla.io import read_mcap


def test_reads_and_decodes_messages(recordings):
    path = sorted(recordings.glob("*.mcap"))[0]
    messages = read_mcap(path)
    topics = {m["topic"] for m in messages}
    assert "/vehicle/command" in topics
    times = [m["log_time_ns"] for m in messages]
    assert times == sorted(times)
    commands = read_mcap(path, topics=["/vehicle/command"])
    assert commands and all(m["topic"] == "/vehicle/command" for m in commands)
    assert len(commands) == sum(m["topic"] == "/vehicle/command" for m in messages)
    assert isinstance(commands[0]["message"], dict) and "header" in commands[0]["message"]
    images = [m for m in messages if m["type"] == "sensor_msgs/msg/CompressedImage"]
    assert images and isinstance(images[0]["message"]["data"], bytes) and images[0]["message"]["data"][:2] == b"\xff\xd8"
    window = read_mcap(path, start_ns=times[0], end_ns=times[len(times) // 2])
    assert 0 < len(window) < len(messages)


def test_not_an_mcap_is_a_value_error(tmp_path):
    bad = tmp_path / "bad.mcap"
    bad.write_bytes(b"not an mcap file at all")
    with pytest.raises(ValueError) as e:
        read_mcap(bad)
    assert "\n" not in str(e.value)
