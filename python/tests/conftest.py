"""Fixtures of the Python package's tests: a small simulated dataset (the
simulator `sensvla simulate` runs, through sensvla.sim.simulate) and the
tiny random policy checkpoint the C++ policy tests use."""
import pytest


@pytest.fixture(scope="session")
def recordings(tmp_path_factory):
    """Two 8 s sequences of the demo preset without faults."""
    import sensvla.sim

    out = tmp_path_factory.mktemp("recordings")
    sensvla.sim.simulate(out, 2, seed=3, duration_s=8.0, faults=False, jobs=2)
    return out


@pytest.fixture(scope="session")
def checkpoint(tmp_path_factory):
    import sensvla

    return sensvla._native.testing.write_tiny_checkpoint(str(tmp_path_factory.mktemp("tiny")), "baseline")
