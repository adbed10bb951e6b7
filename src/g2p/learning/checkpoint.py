"""The inverse map's checkpoint: weights, input scale, architecture, Adam state, metadata."""

from __future__ import annotations

import json
import os
from dataclasses import asdict, fields
from pathlib import Path

import torch

from g2p.io import atomic_write
from g2p.learning.net import AdamState, InverseMap, NetSpec
from g2p.names import Layout

CHECKPOINT_FORMAT = "g2p-inverse-map"
CHECKPOINT_VERSION = 1


def save_checkpoint(model: InverseMap, path: str | os.PathLike, metadata: dict) -> None:
    """Write weights, scale, NetSpec, Adam state and metadata atomically (``io.atomic_write``).

    A linear net's spec is written without ``activation``, as before the setting existed, so
    its file is the same bytes; a spec read without it is linear.

    ``metadata`` must be JSON-serialisable; it is stored as a JSON string so that what is
    loaded back compares exactly like JSON values (tuples become lists, and so on).
    """
    path = Path(path)
    try:
        meta_json = json.dumps(metadata, sort_keys=True, allow_nan=False)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"checkpoint metadata is not JSON-serialisable: {exc}") from exc
    payload = {
        "format": CHECKPOINT_FORMAT,
        "version": CHECKPOINT_VERSION,
        "spec": {f.name: getattr(model.spec, f.name) for f in fields(model.spec)
                 if f.name != "layout" and not (f.name == "activation" and model.spec.linear)}
                | {"layout": model.spec.layout.to_dict()},
        "scale": model.scale.clone(),
        "weights": {k: v.detach().clone() for k, v in model.state_dict().items()},
        "adam": None if model.adam is None else asdict(model.adam),
        "metadata": meta_json,
    }
    def write(tmp: str) -> None:
        with open(tmp, "wb") as fh:
            torch.save(payload, fh)

    atomic_write(path, write)


def load_checkpoint(
    path: str | os.PathLike, expect: dict | None = None
) -> tuple[InverseMap, dict]:
    """Load a checkpoint written by ``save_checkpoint``; returns (model, metadata).

    Raises ValueError naming the file if it is not a valid checkpoint, or if any key of
    ``expect`` is missing from the metadata or differs from it (e.g. another configuration).
    """
    path = Path(path)
    try:
        payload = torch.load(path, map_location="cpu", weights_only=True)
    except FileNotFoundError:
        raise
    except Exception as exc:  # torch raises many types for truncated or foreign files
        raise ValueError(f"{path}: not a readable inverse-map checkpoint ({exc})") from exc
    try:
        if not isinstance(payload, dict) or payload.get("format") != CHECKPOINT_FORMAT:
            raise ValueError("missing inverse-map format marker")
        if payload.get("version") != CHECKPOINT_VERSION:
            raise ValueError(f"unsupported version {payload.get('version')!r}")
        metadata = json.loads(payload["metadata"])
        if not isinstance(metadata, dict):
            raise ValueError("metadata is not a JSON object")
        spec = NetSpec(**{**payload["spec"],
                          "layout": Layout.from_dict(payload["spec"]["layout"])})
        model = InverseMap(spec, payload["scale"].numpy(), seed=0)
        model.load_state_dict(payload["weights"], strict=True)
        adam = payload["adam"]
        if adam is not None:
            n = model.flat.numel()
            moments = (adam["exp_avg"], adam["exp_avg_sq"])
            if any(m.shape != (n,) or m.dtype != torch.float32 for m in moments):
                raise ValueError("Adam state does not match the weights")
            model.adam = AdamState(int(adam["step"]), *(m.contiguous() for m in moments))
    except Exception as exc:
        raise ValueError(f"{path}: invalid inverse-map checkpoint ({exc})") from exc
    for key, want in (expect or {}).items():
        want = json.loads(json.dumps(want))  # compare as JSON values, like the stored ones
        if key not in metadata:
            raise ValueError(f"{path}: metadata has no key {key!r} (expected {want!r})")
        if metadata[key] != want:
            raise ValueError(
                f"{path}: metadata {key!r} is {metadata[key]!r}, expected {want!r}"
            )
    return model, metadata
