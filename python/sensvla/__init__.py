"""sensVLA from Python: the C++ core's Policy, dataset, MCAP reader and
simulator, with no second implementation (docs/python.md).

torch is imported before the extension module so that the extension, which
links LibTorch by soname and carries no RUNPATH of its own, binds to the
LibTorch that torch loaded: one LibTorch per process, whichever of
``import torch`` and ``import sensvla`` comes first.
"""
import pkgutil

# The extension module may live in another directory of sys.path (the build
# tree's python/sensvla) than these sources: let the package span both.
__path__ = pkgutil.extend_path(__path__, __name__)

import torch  # noqa: E402,F401  (first: see above)

from . import _native  # noqa: E402
from . import data, io  # noqa: E402,F401
from .policy import Policy  # noqa: E402,F401

__version__ = "0.1.0"
__all__ = ["Policy", "data", "io", "sim"]


def __getattr__(name):
    # sensvla.sim imports gymnasium: loaded on first use.
    if name == "sim":
        import importlib

        return importlib.import_module(".sim", __name__)
    raise AttributeError(f"module 'sensvla' has no attribute {name!r}")
