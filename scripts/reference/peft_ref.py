#!/usr/bin/env python3
"""PEFT reference for tests/vlm/test_peft_interop.cpp (issue 36).

The other side of the adapter files in src/vlm/lora.cpp: Hugging Face
`peft` on transformers' Qwen3VLForConditionalGeneration, loaded from the
same base checkpoint directory as ours.

  peft_ref.py load BASE ADAPTER INPUTS OUT
      PeftModel.from_pretrained(base, ADAPTER) on an adapter we saved, twice:
      on the plain transformers model (which has no `state_mlp`: how PEFT
      treats our modules_to_save entry), and on one that carries a
      `state_mlp` of our layout (fc2(silu(fc1(s)))), so that its weights load
      through modules_to_save. Runs the prompts of INPUTS with the second.
  peft_ref.py save BASE ADAPTER INPUTS OUT --r R --alpha A --dropout P
                   --targets q_proj,... --layers 2,3 --state-hidden H --seed S
      get_peft_model with that LoraConfig (and modules_to_save=["state_mlp"]
      on a model carrying one), random non-zero A and B, save_pretrained to
      ADAPTER; runs the prompts of INPUTS.

INPUTS (safetensors, from the test): `input_ids.{k}` [T] int64 per prompt k,
with `pixel_values.{k}` [N, 1536] float32 and `image_grid_thw.{k}` [V, 3]
int64 when prompt k has images; `state` [B, 20] float32.
OUT (safetensors): per prompt k, `hidden_states.{k}.{i}` [T, D] for i = 0..L
in transformers' output_hidden_states convention (0 = input embeddings, the
last = the final norm's output), `base_hidden.{k}` [T, D] the final one with
the adapter disabled; `state_mlp` [B, D] (the attached module's output).
JSON on stdout: key accounting and PEFT's warnings.
Everything runs in float32 on the CPU.

  peft_ref.py make-base DIR [--seed S]
      the tiny random Qwen3-VL checkpoint of qwen3vl_make.py (created and
      saved by transformers, hub file layout).
"""
import argparse
import contextlib
import json
import logging
import os
import sys
import warnings

import torch
from torch import nn

from safetensors.torch import load_file, save_file

STATE_DIM = 20  # SPEC §1 state vector


class StateMlp(nn.Module):
    """Our state MLP (src/vlm/state_token.h): fc2(silu(fc1(s)))."""

    def __init__(self, hidden, width):
        super().__init__()
        self.fc1 = nn.Linear(STATE_DIM, hidden)
        self.fc2 = nn.Linear(hidden, width)

    def forward(self, s):
        return self.fc2(nn.functional.silu(self.fc1(s)))


def load_base(base, state_hidden=0):
    from transformers import Qwen3VLForConditionalGeneration

    model = Qwen3VLForConditionalGeneration.from_pretrained(base, dtype=torch.float32, attn_implementation="eager")
    if state_hidden > 0:
        model.state_mlp = StateMlp(state_hidden, model.config.text_config.hidden_size)
    return model.eval()


@contextlib.contextmanager
def recorded_warnings(out):
    """Collects Python warnings and peft/transformers log records into `out`."""

    class Handler(logging.Handler):
        def emit(self, record):
            out.append(record.getMessage())

    handler = Handler(logging.WARNING)
    loggers = [logging.getLogger(n) for n in ("peft", "transformers")]
    for lg in loggers:
        lg.addHandler(handler)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            yield
        finally:
            out.extend(str(w.message) for w in caught)
            for lg in loggers:
                lg.removeHandler(handler)


def key_accounting(peft_model, adapter_file):
    """What the file holds against what the PEFT model saves, and whether
    every tensor both have arrived unchanged."""
    from peft import get_peft_model_state_dict

    file = load_file(adapter_file)
    model = get_peft_model_state_dict(peft_model)
    loaded_equal = all(torch.equal(file[k].float(), model[k].detach().float()) for k in file.keys() & model.keys())
    return {
        "missing": sorted(model.keys() - file.keys()),
        "unexpected": sorted(file.keys() - model.keys()),
        "matched": len(file.keys() & model.keys()),
        "loaded_equal": bool(loaded_equal),
    }


def lora_module_names(peft_model):
    from peft.tuners.lora import LoraLayer

    return sorted(n for n, m in peft_model.named_modules() if isinstance(m, LoraLayer))


def run_prompts(peft_model, inputs):
    """output_hidden_states and adapter-free final hidden states per prompt."""
    image_token = peft_model.get_base_model().config.image_token_id
    out = {}
    k = 0
    while f"input_ids.{k}" in inputs:
        args = {"input_ids": inputs[f"input_ids.{k}"].unsqueeze(0)}
        args["attention_mask"] = torch.ones_like(args["input_ids"])
        if f"pixel_values.{k}" in inputs:
            args["pixel_values"] = inputs[f"pixel_values.{k}"]
            args["image_grid_thw"] = inputs[f"image_grid_thw.{k}"]
            # What the processor returns beside input_ids: 1 marks image tokens (M-RoPE needs it).
            args["mm_token_type_ids"] = (args["input_ids"] == image_token).int()
        with torch.no_grad():
            res = peft_model(**args, output_hidden_states=True)
            for i, h in enumerate(res.hidden_states):
                out[f"hidden_states.{k}.{i}"] = h[0]
            with peft_model.disable_adapter():
                out[f"base_hidden.{k}"] = peft_model(**args, output_hidden_states=True).hidden_states[-1][0]
        k += 1
    hf = peft_model.get_base_model()
    if "state" in inputs and hasattr(hf, "state_mlp"):
        with torch.no_grad():
            out["state_mlp"] = hf.state_mlp(inputs["state"])
    return {k: v.contiguous() for k, v in out.items()}


def make_base(out, seed):
    sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
    from qwen3vl_make import make_checkpoint

    make_checkpoint(out, preset="tiny", seed=seed, processor_files="separate")
    print(json.dumps({"dir": out}))


def cmd_load(a):
    from peft import PeftModel

    report = {}
    adapter_file = os.path.join(a.adapter, "adapter_model.safetensors")
    # 1. The plain transformers model: it has no state_mlp.
    plain_warnings = []
    with recorded_warnings(plain_warnings):
        plain = PeftModel.from_pretrained(load_base(a.base), a.adapter)
    report["plain"] = {"warnings": plain_warnings, **key_accounting(plain, adapter_file)}
    del plain
    # 2. With our state MLP attached, sized from the file.
    file = load_file(adapter_file)
    fc1 = file.get("base_model.model.state_mlp.fc1.weight")
    hidden = fc1.shape[0] if fc1 is not None else 0
    with_state_warnings = []
    with recorded_warnings(with_state_warnings):
        model = PeftModel.from_pretrained(load_base(a.base, hidden), a.adapter)
    model.eval()
    report["with_state_mlp"] = {"warnings": with_state_warnings, **key_accounting(model, adapter_file)}
    report["lora_modules"] = lora_module_names(model)
    report["config"] = model.peft_config["default"].to_dict()
    report["config"] = {k: (sorted(v) if isinstance(v, set) else v) for k, v in report["config"].items()
                        if k in ("r", "lora_alpha", "lora_dropout", "target_modules", "layers_to_transform",
                                 "layers_pattern", "modules_to_save", "use_rslora", "use_dora")}
    save_file(run_prompts(model, load_file(a.inputs)), a.out)
    print(json.dumps(report))


def randomise(peft_model, seed):
    """Non-zero A and B (B = 0 would make the adapter invisible) and a random
    state MLP, from one seeded generator in name order."""
    gen = torch.Generator().manual_seed(seed)
    with torch.no_grad():
        for name, p in sorted(peft_model.named_parameters(), key=lambda kv: kv[0]):
            if ".lora_A." in name:
                bound = 1.0 / p.shape[1] ** 0.5
                p.copy_(torch.rand(p.shape, generator=gen) * 2 * bound - bound)
            elif ".lora_B." in name:
                p.copy_(torch.randn(p.shape, generator=gen) * (0.5 / p.shape[1] ** 0.5))
            elif "state_mlp.modules_to_save." in name:
                p.copy_(torch.randn(p.shape, generator=gen) * 0.3)


def cmd_save(a):
    from peft import LoraConfig, get_peft_model

    torch.manual_seed(a.seed)
    config = LoraConfig(
        r=a.r,
        lora_alpha=a.alpha,
        lora_dropout=a.dropout,
        target_modules=a.targets.split(","),
        layers_to_transform=[int(x) for x in a.layers.split(",")],
        layers_pattern="layers",
        modules_to_save=["state_mlp"] if a.state_hidden > 0 else None,
    )
    save_warnings = []
    with recorded_warnings(save_warnings):
        model = get_peft_model(load_base(a.base, a.state_hidden), config)
        randomise(model, a.seed)
        model.eval()
        model.save_pretrained(a.adapter)
    report = {"warnings": save_warnings, "lora_modules": lora_module_names(model),
              "saved": sorted(load_file(os.path.join(a.adapter, "adapter_model.safetensors")).keys())}
    save_file(run_prompts(model, load_file(a.inputs)), a.out)
    print(json.dumps(report))


def main():
    torch.set_num_threads(int(os.environ.get("SENSVLA_REF_THREADS", "2")))
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    sub = p.add_subparsers(dest="cmd", required=True)
    m = sub.add_parser("make-base")
    m.add_argument("dir")
    m.add_argument("--seed", type=int, default=0)
    for name in ("load", "save"):
        s = sub.add_parser(name)
        for arg in ("base", "adapter", "inputs", "out"):
            s.add_argument(arg)
    s = sub.choices["save"]
    s.add_argument("--r", type=int, required=True)
    s.add_argument("--alpha", type=float, required=True)
    s.add_argument("--dropout", type=float, default=0.0)
    s.add_argument("--targets", required=True)
    s.add_argument("--layers", required=True)
    s.add_argument("--state-hidden", type=int, default=0)
    s.add_argument("--seed", type=int, default=0)
    a = p.parse_args()
    try:
        if a.cmd == "make-base":
            make_base(a.dir, a.seed)
        else:
            cmd_load(a) if a.cmd == "load" else cmd_save(a)
    except (OSError, ValueError, KeyError) as e:
        print(f"peft_ref.py {a.cmd}: {e}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
