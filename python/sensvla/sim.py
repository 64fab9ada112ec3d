"""sensvla.sim: the simulator from Python.

``simulate(out, sequences=..., seed=..., preset="demo", scenario="mixed",
duration_s=60, faults=True)`` records a dataset directory exactly as
``sensvla simulate`` does (one MCAP per sequence) and returns one result
dict per sequence (path, scenario, messages, sim_seconds, loading_cycles).
"""
from . import _native

__all__ = ["simulate"]


def simulate(out, sequences=1, *, seed=0, preset="demo", scenario="mixed", duration_s=60.0, faults=True, jobs=1):
    return _native.simulate(str(out), int(sequences), int(seed), preset, scenario, float(duration_s), bool(faults),
                            int(jobs))
