"""One LibTorch per process, whichever of torch and sensvla is imported first."""
import subprocess
import sys

import pytest

PROBE = """
import {first}, {second}
import sensvla, torch
libs = sorted({{line.split()[-1] for line in open('/proc/self/maps') if 'libtorch_cpu.so' in line}})
assert len(libs) == 1, libs
assert libs[0].startswith(torch.__path__[0]), (libs, torch.__path__)
print(libs[0])
"""


@pytest.mark.parametrize("first,second", [("torch", "sensvla"), ("sensvla", "torch")])
def test_one_libtorch_whatever_the_import_order(first, second):
    out = subprocess.run([sys.executable, "-c", PROBE.format(first=first, second=second)], capture_output=True,
                         text=True)
    assert out.returncode == 0, out.stderr
    assert "libtorch_cpu.so" in out.stdout
