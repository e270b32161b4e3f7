"""Writes the bad weight files kept in tests/fuzz/regressions/safetensors/ (one per way a shared
safetensors file can lie), from a small exported discriminator. Each is refused by
DiscriminatorNetwork.load or DiscriminatorCost with the message test_bad_inputs.py expects; the
fuzz run replays them too. Rerun after changing the exporter:  .venv/bin/python tools/make-bad-weights.py
"""

from __future__ import annotations

import json
import struct
import tempfile
from collections.abc import Callable
from pathlib import Path

OUT = Path(__file__).resolve().parents[1] / "tests" / "fuzz" / "regressions" / "safetensors"


def split(raw: bytes) -> tuple[dict, bytes]:
    size = struct.unpack("<Q", raw[:8])[0]
    return json.loads(raw[8:8 + size]), raw[8 + size:]


def join(header: dict, data: bytes) -> bytes:
    text = json.dumps(header).encode()
    return struct.pack("<Q", len(text)) + text + data


def good_file() -> bytes:
    import torch

    from advplan import discriminator as D

    torch.manual_seed(0)
    model = D.Discriminator(D.Architecture(samples=8, channels=(4, 4), strides=(2, 2)))
    with tempfile.TemporaryDirectory() as folder:
        return D.export_discriminator(model, Path(folder) / "good.safetensors", key_links=["shoulder", "elbow", "hand"]).read_bytes()


def cases(raw: bytes) -> dict[str, bytes]:
    header, data = split(raw)
    last = max((k for k in header if k != "__metadata__"), key=lambda k: header[k]["data_offsets"][1])

    def edit(change: Callable[[dict], None], tail: bytes = b"") -> bytes:
        changed = json.loads(json.dumps(header))
        change(changed)
        return join(changed, data + tail)

    def meta(key: str, value: str) -> Callable[[dict], None]:
        return lambda h: h["__metadata__"].update({key: value})

    return {
        # What issue 15 found loading: negative offsets, 4 bytes apart, read before the buffer.
        "negative-offsets": edit(lambda h: h["fc.bias"].update(data_offsets=[-1000, -996])),
        "offset-2^64-1": edit(lambda h: h["fc.bias"].update(data_offsets=[2**64 - 5, 2**64 - 1])),
        "offset-beyond-2^64": edit(lambda h: h["fc.bias"].update(data_offsets=[2**64, 2**64 + 4])),
        "offsets-reversed": edit(lambda h: h["fc.bias"].update(data_offsets=h["fc.bias"]["data_offsets"][::-1])),
        "offsets-overlap": edit(lambda h: h["fc.bias"].update(data_offsets=[0, 4])),
        "offset-past-end": edit(lambda h: h[last].update(data_offsets=[h[last]["data_offsets"][0], len(data) + 4])),
        "bytes-owned-by-nobody": edit(lambda h: None, tail=b"\0" * 8),
        "tensor-not-in-network": edit(lambda h: h.update(extra={"dtype": "F32", "shape": [2], "data_offsets": [len(data), len(data) + 8]}),
                                      tail=b"\0" * 8),
        "negative-dimension": edit(lambda h: h["fc.bias"].update(shape=[-1])),
        "integer-with-suffix": edit(meta("samples", "8abc")),
        "integer-with-space": edit(meta("width", " 6")),
        "fractional-channels": edit(meta("channels", "[4, 4.5]")),
        "channels-not-a-list": edit(meta("channels", '{"a": 4}')),
        "metadata-not-an-object": edit(lambda h: h.update(__metadata__=["format"])),
    }


def main() -> None:
    OUT.mkdir(parents=True, exist_ok=True)
    for name, content in cases(good_file()).items():
        (OUT / f"{name}.safetensors").write_bytes(content)
        print(OUT / f"{name}.safetensors", len(content), "bytes")


if __name__ == "__main__":
    main()
