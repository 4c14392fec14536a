"""Saving and loading fitted reconstructors as one file, loadable with ``weights_only=True``.

A model file holds a plain description of the model (its class and constructor arguments,
recursively, as LightningCLI configs write them: ``{"class_path": ..., "init_args": ...}``),
its ``state_dict`` and user metadata (sampling rate, drive and sensor names). Loading
rebuilds the model from the description and loads the weights. Nothing is unpickled, and
only ``torch.nn.Module`` or :class:`~torchrr.params.Params` classes from torchrr's own
modules are built, unless the caller trusts more module prefixes (``trust=("mypackage",)``
for a user's regressor), so a model file from elsewhere cannot make the loader call
arbitrary code. Every estimator with ``get_params`` (the reconstructors, the library's
regressors and neural maps, and a user's map that follows :mod:`torchrr.params`) can be
saved.
"""

from __future__ import annotations

import importlib
import io as _io
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import torch
from torch import nn

from torchrr._files import atomic_write
from torchrr.params import Params

__all__ = ["describe", "build", "load_model", "save_model"]

_PLAIN = (str, int, float, bool, type(None))


def describe(obj: Any) -> Any:
    """A plain (JSON-like) description of an estimator and its constructor arguments."""
    if isinstance(obj, _PLAIN):
        return obj
    if isinstance(obj, (list, tuple)):
        return [describe(v) for v in obj]
    if isinstance(obj, Mapping):
        return {str(k): describe(v) for k, v in obj.items()}
    if isinstance(obj, torch.Tensor):
        # Weights travel in the state_dict; the description keeps the shape to build into.
        return {"tensor": list(obj.shape), "dtype": str(obj.dtype).removeprefix("torch.")}
    if hasattr(obj, "get_params") and not isinstance(obj, type):
        cls = type(obj)
        return {
            "class_path": f"{cls.__module__}.{cls.__qualname__}",
            "init_args": {k: describe(v) for k, v in obj.get_params(deep=False).items()},
        }
    raise TypeError(
        f"Cannot describe {type(obj).__name__} for a model file: give it get_params "
        "(torchrr.params.Params) or use plain hyper-parameters."
    )


def _allowed_class(class_path: str, trust: tuple[str, ...]) -> type:
    module, _, name = class_path.rpartition(".")
    if not any(module == t or module.startswith(t + ".") for t in ("torchrr", *trust)):
        raise ValueError(
            f"The model file names the class {class_path!r} outside torchrr; pass "
            f"trust=({module.split('.')[0]!r},) if you trust that package."
        )
    cls = getattr(importlib.import_module(module), name, None)
    if not (isinstance(cls, type) and issubclass(cls, (nn.Module, Params))):
        raise ValueError(f"{class_path!r} is not a torch.nn.Module or Params class.")
    return cls


def build(description: Any, *, trust: tuple[str, ...] = ()) -> Any:
    """The object a :func:`describe` description stands for (unfitted).

    Args:
        description: what :func:`describe` returned.
        trust: module prefixes beyond ``torchrr`` whose classes may be built.
    """
    if isinstance(description, Mapping) and "class_path" in description:
        cls = _allowed_class(str(description["class_path"]), tuple(trust))
        init = dict(description.get("init_args") or {})
        return cls(**{k: build(v, trust=trust) for k, v in init.items()})
    if isinstance(description, Mapping) and "tensor" in description:
        dtype = getattr(torch, str(description.get("dtype", "float64")))
        if not isinstance(dtype, torch.dtype):
            raise ValueError(f"Unknown tensor dtype {description.get('dtype')!r} in a model file.")
        return torch.zeros([int(n) for n in description["tensor"]], dtype=dtype)
    if isinstance(description, list):
        return [build(v, trust=trust) for v in description]
    if isinstance(description, Mapping):
        return {k: build(v, trust=trust) for k, v in description.items()}
    return description


def save_model(
    path: str | Path,
    model: nn.Module,
    *,
    metadata: Mapping[str, Any] | None = None,
    overwrite: bool = False,
) -> Path:
    """Write a fitted model, its description and ``metadata`` atomically to ``path``."""
    path = Path(path)
    if path.exists() and not overwrite:
        raise FileExistsError(f"{path} exists; pass overwrite=True to replace it.")
    payload = {
        "format": "torchrr-model-1",
        "model": describe(model),
        "state_dict": model.state_dict(),
        "metadata": describe(dict(metadata or {})),
    }
    buf = _io.BytesIO()
    torch.save(payload, buf)
    return atomic_write(path, lambda tmp: tmp.write_bytes(buf.getvalue()))


def load_model(
    path: str | Path, *, trust: tuple[str, ...] = ()
) -> tuple[nn.Module, dict[str, Any]]:
    """Read a model file written by :func:`save_model`: ``(model, metadata)``.

    Args:
        path: the model file.
        trust: module prefixes beyond ``torchrr`` whose classes may be built.

    Raises:
        FileNotFoundError: when ``path`` does not exist.
        ValueError: for a file that is not a torchrr model file.
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"{path}: no such model file.")
    try:
        payload = torch.load(path, weights_only=True, map_location="cpu")
    except Exception as err:  # torch raises several types for foreign or damaged files
        raise ValueError(f"{path}: not a readable torchrr model file ({err}).") from None
    if not isinstance(payload, dict) or payload.get("format") != "torchrr-model-1":
        raise ValueError(f"{path}: not a torchrr model file (no 'torchrr-model-1' format).")
    model = build(payload["model"], trust=trust)
    state = payload["state_dict"]
    dtypes = {t.dtype for t in state.values() if torch.is_tensor(t) and t.is_floating_point()}
    if len(dtypes) == 1:  # parameters are built in the default dtype: follow the file's
        model.to(dtypes.pop())
    model.load_state_dict(state)
    return model.eval(), dict(payload["metadata"])
