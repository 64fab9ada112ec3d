#!/usr/bin/env python3
"""Reference outputs of Hugging Face transformers' Qwen3-VL for the parity tests.

Reads one JSON job on stdin and writes safetensors files whose tensor names
are those of `sensvla vlm forward`, so a test compares them name by name.

  qwen3vl_ref.py forward     {"dir": D, "cases": [{"images": [PATH, ...], "prompt": TEXT,
                              "layers": N|null, "dtype": "float32"|"bfloat16",
                              "logits": bool, "out": FILE}, ...]}
      The checkpoint's own processor (AutoProcessor.from_pretrained(D), i.e. the
      torchvision backend) runs apply_chat_template on one user turn - the images
      by path, then the text - with add_generation_prompt=True; then
      Qwen3VLForConditionalGeneration (num_hidden_layers = N when given) runs with
      output_hidden_states=True. Writes input_ids [T], position_ids [3, T] (from
      model.model.get_rope_index), pixel_values, image_grid_thw, hidden_states.{i}
      [T, D] for i = 0..N, image_embeds and deepstack.{k} [M, D] (the vision
      tower's merger and DeepStack mergers, all images concatenated), and
      logits [T, V] when asked.

  qwen3vl_ref.py preprocess  {"dir": D, "images": [PATH, ...], "out": FILE,
                              "make": [{"path": P, "kind": K, "height": H, "width": W, "seed": S}]}
      First writes the "make" pictures with PIL (K: PNGs rgba, grey, palette,
      gamma - RGB with a gAMA 1.0 chunk - or rgb16, 16 bits per sample; exifN,
      a JPEG with EXIF orientation N), then per image i: fast.{i}.pixel_values / fast.{i}.grid (the default processor
      given the path: torchvision decodes), fast_pil.{i}.* (the same processor
      given a PIL image, EXIF orientation applied as load_image does), pil.{i}.*
      (AutoImageProcessor with backend="pil"), and the decoded pixels
      decoded_tv.{i} / decoded_pil.{i} [H, W, 3] uint8. Prints, per
      image, the size transformers' smart_resize and qwen-vl-utils' smart_resize
      choose with the checkpoint's pixel budget.

Prints one JSON document on stdout.
"""

import json
import sys
import warnings

import torch

warnings.filterwarnings("ignore")


def _processor(directory):
    from transformers import AutoProcessor

    return AutoProcessor.from_pretrained(directory)


def _messages(images, prompt):
    content = [{"type": "image", "path": p} for p in images] + [{"type": "text", "text": prompt}]
    return [{"role": "user", "content": content}]


def _model(directory, layers, dtype):
    from transformers import AutoConfig, Qwen3VLForConditionalGeneration

    config = AutoConfig.from_pretrained(directory)
    if layers is not None:
        config.text_config.num_hidden_layers = layers
    model = Qwen3VLForConditionalGeneration.from_pretrained(directory, config=config, dtype=getattr(torch, dtype))
    return model.eval()


def forward(job):
    from safetensors.torch import save_file

    processor = _processor(job["dir"])
    report = [None] * len(job["cases"])
    # One model in memory at a time (the 2B-width one is 2.4 GB in float32).
    key_of = lambda case: (case.get("layers") or 0, case.get("dtype", "float32"))
    model, loaded = None, None
    for index, case in sorted(enumerate(job["cases"]), key=lambda ic: key_of(ic[1])):
        if key_of(case) != loaded:
            model = None
            model, loaded = _model(job["dir"], case.get("layers"), key_of(case)[1]), key_of(case)
        inputs = processor.apply_chat_template(_messages(case["images"], case["prompt"]), add_generation_prompt=True,
                                               tokenize=True, return_dict=True, return_tensors="pt")
        with torch.no_grad():
            out = model(**inputs, output_hidden_states=True)
            position_ids, _ = model.model.get_rope_index(inputs["input_ids"], inputs["mm_token_type_ids"],
                                                         image_grid_thw=inputs["image_grid_thw"],
                                                         attention_mask=inputs["attention_mask"])
        tensors = {
            "input_ids": inputs["input_ids"][0],
            "position_ids": position_ids[:, 0],
            "pixel_values": inputs["pixel_values"],
            "image_grid_thw": inputs["image_grid_thw"],
            "image_embeds": torch.cat(out.image_outputs.pooler_output, 0),
        }
        for i, h in enumerate(out.hidden_states):
            tensors[f"hidden_states.{i}"] = h[0]
        for k, feature in enumerate(out.image_outputs.deepstack_features):
            tensors[f"deepstack.{k}"] = torch.cat(feature, 0)
        if case.get("logits"):
            tensors["logits"] = out.logits[0]
        save_file({k: v.contiguous() for k, v in tensors.items()}, case["out"])
        report[index] = {"out": case["out"], "tokens": int(inputs["input_ids"].shape[1]),
                         "hidden_states": len(out.hidden_states),
                         "text": processor.apply_chat_template(_messages(case["images"], case["prompt"]),
                                                               add_generation_prompt=True, tokenize=False)}
        del out
    return {"cases": report}


def _make_picture(path, kind, height, width, seed):
    """Files our RGB encoders never write, for the decoder comparison."""
    import struct
    import zlib

    import numpy as np
    from PIL import Image, PngImagePlugin

    rng = np.random.default_rng(seed)
    rgb = rng.integers(0, 256, (height, width, 3), dtype=np.uint8)
    if kind == "rgba":
        alpha = rng.integers(0, 256, (height, width, 1), dtype=np.uint8)
        Image.fromarray(np.concatenate([rgb, alpha], 2), "RGBA").save(path)
    elif kind == "grey":
        Image.fromarray(rgb[..., 0], "L").save(path)
    elif kind == "palette":
        Image.fromarray(rgb).convert("P", palette=Image.ADAPTIVE, colors=64).save(path)
    elif kind == "gamma":
        info = PngImagePlugin.PngInfo()
        info.add(b"gAMA", (100000).to_bytes(4, "big"))  # gamma 1.0: a linear-light file
        Image.fromarray(rgb).save(path, pnginfo=info)
    elif kind.startswith("exif"):  # a JPEG with EXIF orientation N (exif6: rotate 90 clockwise to view)
        exif = Image.Exif()
        exif[0x0112] = int(kind[4:])
        Image.fromarray(rgb).save(path, "JPEG", quality=90, exif=exif.tobytes())
    elif kind == "rgb16":  # PIL cannot write 16-bit RGB: the chunks by hand
        samples = rng.integers(0, 65536, (height, width, 3), dtype=np.uint16).astype(">u2")
        raw = b"".join(b"\x00" + samples[y].tobytes() for y in range(height))
        chunk = lambda t, d: struct.pack(">I", len(d)) + t + d + struct.pack(">I", zlib.crc32(t + d) & 0xFFFFFFFF)
        header = struct.pack(">IIBBBBB", width, height, 16, 2, 0, 0, 0)
        with open(path, "wb") as f:
            f.write(b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", header) + chunk(b"IDAT", zlib.compress(raw)) +
                    chunk(b"IEND", b""))
    else:
        raise ValueError(f"kind: expected rgba, grey, palette, gamma, exifN or rgb16, found {kind!r}")


def preprocess(job):
    from PIL import Image, ImageOps
    from safetensors.torch import save_file
    from torchvision.io import ImageReadMode, decode_image
    from transformers.models.qwen2_vl.image_processing_qwen2_vl import smart_resize as hf_smart_resize
    from qwen_vl_utils.vision_process import smart_resize as qvu_smart_resize

    from transformers import AutoImageProcessor

    for m in job.get("make", []):
        _make_picture(m["path"], m["kind"], m["height"], m["width"], m["seed"])
    fast = _processor(job["dir"]).image_processor
    slow = AutoImageProcessor.from_pretrained(job["dir"], backend="pil")
    factor = fast.patch_size * fast.merge_size
    lo, hi = fast.size.shortest_edge, fast.size.longest_edge
    tensors, images = {}, []
    for i, path in enumerate(job["images"]):
        # What transformers' load_image does with a file: EXIF orientation applied.
        pil = ImageOps.exif_transpose(Image.open(path)).convert("RGB")
        tensors[f"decoded_pil.{i}"] = torch.from_numpy(__import__("numpy").asarray(pil).copy())
        tv = decode_image(path, mode=ImageReadMode.RGB, apply_exif_orientation=True).permute(1, 2, 0).contiguous()
        tensors[f"decoded_tv.{i}"] = tv if tv.dtype == torch.uint8 else tv.to(torch.int32)  # 16-bit PNGs: uint16
        for name, processor, image in (("fast", fast, path), ("fast_pil", fast, pil), ("pil", slow, pil)):
            got = processor(images=[image], return_tensors="pt")
            tensors[f"{name}.{i}.pixel_values"] = got["pixel_values"]
            tensors[f"{name}.{i}.grid"] = got["image_grid_thw"]
        h, w = pil.height, pil.width
        entry = {"path": path, "height": h, "width": w,
                 "transformers": list(hf_smart_resize(h, w, factor=factor, min_pixels=lo, max_pixels=hi))}
        try:
            entry["qwen_vl_utils"] = list(qvu_smart_resize(h, w, factor=factor, min_pixels=lo, max_pixels=hi))
        except (ValueError, AssertionError) as e:
            entry["qwen_vl_utils_error"] = str(e)
        images.append(entry)
    save_file({k: v.contiguous() for k, v in tensors.items()}, job["out"])
    return {"factor": factor, "min_pixels": lo, "max_pixels": hi, "images": images}


def main():
    if len(sys.argv) != 2 or sys.argv[1] not in ("forward", "preprocess"):
        print("usage: qwen3vl_ref.py forward|preprocess < job.json", file=sys.stderr)
        return 2
    job = json.load(sys.stdin)
    torch.manual_seed(0)
    result = forward(job) if sys.argv[1] == "forward" else preprocess(job)
    print(json.dumps(result))
    return 0


if __name__ == "__main__":
    sys.exit(main())
