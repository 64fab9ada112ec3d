"""Reference side of tests/core/test_safetensors_interop.cpp: the official
Python `safetensors` library (its Rust core, through the torch and numpy
front ends) reading files sensvla wrote and writing files for sensvla to read.

  safetensors_ref.py describe FILE      load FILE, print what the library sees
  safetensors_ref.py write-torch FILE   write FILE with safetensors.torch.save_file
  safetensors_ref.py write-numpy FILE   write FILE with safetensors.numpy.save_file
  safetensors_ref.py write-unsupported DIR
      one file per dtype the library writes and sensvla does not read
      (U16, U32, U64, F8_E4M3, F8_E5M2), each holding tensor "x"; prints
      {dtype name: path}

Every command prints one JSON document on stdout:
  {"metadata": {...} | null,
   "tensors": {name: {"dtype": "F32", "shape": [..], "hex": "<raw LE bytes>",
                      "values": [flattened, row-major]}}}
For the write commands it describes the tensors as they were handed to the
library (before saving), so the reader under test is compared with the
writer's input, not with a second read of the file. Float values are given
as float64 numbers (exact for every float dtype); NaN and infinities as the
strings "nan", "inf", "-inf" (JSON has no such numbers); the hex carries the
exact bits (signed zeros, NaN payloads). Errors: one line on stderr, exit 2.
"""

import hashlib
import json
import math
import sys

import numpy as np
import torch
from safetensors import safe_open
from safetensors.numpy import save_file as save_numpy
from safetensors.torch import load_file, save_file

# torch dtype -> safetensors dtype name, for the dtypes sensvla reads.
TORCH_NAMES = {
    torch.float64: "F64", torch.float32: "F32", torch.float16: "F16", torch.bfloat16: "BF16",
    torch.int64: "I64", torch.int32: "I32", torch.int16: "I16", torch.int8: "I8",
    torch.uint8: "U8", torch.bool: "BOOL",
}
FLOATS = (torch.float64, torch.float32, torch.float16, torch.bfloat16)


def plain_float(x):
    if math.isnan(x):
        return "nan"
    if math.isinf(x):
        return "inf" if x > 0 else "-inf"
    return x


def raw_bytes(t):
    if t.numel() == 0:
        return b""
    return t.contiguous().reshape(-1).view(torch.uint8).numpy().tobytes()


def describe_tensor(t, dtype_name):
    flat = t.contiguous().reshape(-1)
    if t.dtype in FLOATS:
        values = [plain_float(v) for v in flat.to(torch.float64).tolist()]
    else:
        values = flat.tolist()
    return {"dtype": dtype_name, "shape": list(t.shape), "hex": raw_bytes(t).hex(), "values": values}


def describe(path):
    # Two independent paths through the library: safe_open (lazy, gives the
    # header's dtype name and the metadata) and load_file (eager).
    loaded = load_file(path)
    out = {}
    with safe_open(path, framework="pt") as f:
        metadata = f.metadata()
        names = list(f.keys())
        for name in names:
            dtype_name = f.get_slice(name).get_dtype()
            lazy = f.get_tensor(name)
            if lazy.dtype != loaded[name].dtype or lazy.shape != loaded[name].shape or \
                    raw_bytes(lazy) != raw_bytes(loaded[name]):
                raise ValueError(f"{path}: tensor {name!r}: safe_open and load_file disagree")
            out[name] = describe_tensor(loaded[name], dtype_name)
    if sorted(loaded) != sorted(names):
        raise ValueError(f"{path}: load_file gives {sorted(loaded)}, safe_open {sorted(names)}")
    return {"metadata": metadata, "tensors": out}


def special_floats(t):
    """Overwrites the first elements with values every float format must keep."""
    specials = [0.0, -0.0, 1.0, -2.5, float("inf"), float("-inf"), float("nan"), 65504.0, 1e-7, -3.0e-5]
    flat = t.view(-1)
    for i, v in enumerate(specials[: flat.numel()]):
        flat[i] = v
    return t


def torch_tensors():
    g = torch.Generator().manual_seed(20261224)
    tensors = {}
    for dtype, name in TORCH_NAMES.items():
        key = name.lower()
        if dtype in FLOATS:
            t = torch.randn(3, 4, 5, generator=g, dtype=torch.float64).to(dtype)
            tensors[f"model.{key}.weight"] = special_floats(t)
            tensors[f"model.{key}.scalar"] = torch.tensor(-1.75, dtype=dtype)
        elif dtype == torch.bool:
            tensors[f"model.{key}.weight"] = torch.rand(3, 4, 5, generator=g) > 0.5
            tensors[f"model.{key}.scalar"] = torch.tensor(True)
        else:
            info = torch.iinfo(dtype)
            t = torch.randint(info.min, info.max, (3, 4, 5), generator=g, dtype=torch.int64).to(dtype)
            t.view(-1)[0] = info.min
            t.view(-1)[1] = info.max
            tensors[f"model.{key}.weight"] = t
            tensors[f"model.{key}.scalar"] = torch.tensor(info.min + 1, dtype=dtype)
        tensors[f"model.{key}.empty"] = torch.zeros(2, 0, 3, dtype=dtype)
    # A larger one (several pages), one with a unicode name, a 1-element vector.
    tensors["big"] = torch.randn(301, 257, generator=g)
    tensors["größe.ünïcode"] = torch.arange(7, dtype=torch.int32)
    tensors["one"] = torch.tensor([42], dtype=torch.int16)
    return tensors


NUMPY_NAMES = {
    np.float64: "F64", np.float32: "F32", np.float16: "F16", np.int64: "I64", np.int32: "I32",
    np.int16: "I16", np.int8: "I8", np.uint8: "U8", np.bool_: "BOOL",
}


def numpy_tensors():
    rng = np.random.default_rng(7)
    arrays = {}
    for dtype, name in NUMPY_NAMES.items():
        key = name.lower()
        if np.issubdtype(dtype, np.floating):
            a = rng.standard_normal((2, 3, 7)).astype(dtype)
            a.reshape(-1)[:3] = [np.inf, -0.0, np.nan]
        elif dtype == np.bool_:
            a = rng.random((2, 3, 7)) > 0.5
        else:
            info = np.iinfo(dtype)
            a = rng.integers(info.min, info.max, size=(2, 3, 7), dtype=dtype, endpoint=True)
        arrays[f"np.{key}"] = a
        arrays[f"np.{key}.scalar"] = np.array(a.reshape(-1)[4], dtype=dtype)
        arrays[f"np.{key}.empty"] = np.zeros((0,), dtype=dtype)
    # (No Fortran-order array: save_file requires C-contiguous input, and
    # writes a Fortran array's memory as it lies, so its file would read back
    # transposed in any reader.)
    return arrays


METADATA = {
    "format": "pt",
    "writer": "python safetensors",
    "unicode": "Radlader – ホイールローダ ✓",
    "quotes \"and\" \\backslash": "line\nbreak\ttab",
    "empty": "",
}


def main():
    if len(sys.argv) != 3:
        raise ValueError("usage: safetensors_ref.py describe|write-torch|write-numpy|write-unsupported PATH")
    command, path = sys.argv[1], sys.argv[2]
    if command == "describe":
        doc = describe(path)
    elif command == "write-torch":
        tensors = torch_tensors()
        save_file(tensors, path, metadata=METADATA)
        doc = {"metadata": METADATA,
               "tensors": {k: describe_tensor(v, TORCH_NAMES[v.dtype]) for k, v in tensors.items()}}
    elif command == "write-numpy":
        arrays = numpy_tensors()
        save_numpy(arrays, path, metadata={"writer": "safetensors.numpy"})
        doc = {"metadata": {"writer": "safetensors.numpy"},
               "tensors": {k: describe_tensor(torch.from_numpy(v.copy()), NUMPY_NAMES[v.dtype.type])
                           for k, v in arrays.items()}}
    elif command == "write-unsupported":
        doc = {}
        for dtype, name in [(torch.uint16, "U16"), (torch.uint32, "U32"), (torch.uint64, "U64"),
                            (torch.float8_e4m3fn, "F8_E4M3"), (torch.float8_e5m2, "F8_E5M2")]:
            file = f"{path}/{name}.safetensors"
            save_file({"x": torch.ones(3, dtype=torch.float32).to(dtype), "ok": torch.ones(2)}, file)
            doc[name] = file
    else:
        raise ValueError(f"unknown command {command!r} "
                         "(expected describe, write-torch, write-numpy or write-unsupported)")
    json.dump(doc, sys.stdout)
    sys.stdout.write("\n")


if __name__ == "__main__":
    try:
        main()
    except Exception as e:  # one line, exit 2, as the project's tools do
        print(f"safetensors_ref: {type(e).__name__}: {e}".replace("\n", " "), file=sys.stderr)
        sys.exit(2)
