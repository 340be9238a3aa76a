"""Checkpoint payloads made of tensors and plain data only, so they load with ``torch.load(weights_only=True)``.

``torch.load(weights_only=True)`` refuses every pickled global outside torch's small allow-list, numpy arrays
included, and that refusal is what makes a shared checkpoint safe to open (a crafted pickle cannot run code).
Instead of allow-listing numpy, :func:`encode` rewrites a learner's state before ``torch.save``:

* ``np.ndarray`` -> a tagged dict ``{ARRAY_TAG: 1, "dtype": "<f4", "shape": [...], "data": tensor}``; the tensor
  has the array's own dtype (bool, int8..int64, uint8..uint64, float16/32/64, complex64/128) and shape, in native
  byte order. Arrays of ``str`` / ``bytes`` keep their items as a list (``"items"`` instead of ``"data"``);
  object, structured and datetime arrays are refused (:class:`CodecError`), there is no safe plain form for them;
* numpy scalars (``np.float64(1.0)``, ``np.bool_``, ...) -> the Python scalar;
* dicts (and ``OrderedDict``, e.g. a module's ``state_dict``), lists and tuples are walked recursively; ``None``,
  bool, int, float, complex, str, bytes, tensors, ``torch.Size`` / ``dtype`` / ``device`` pass unchanged;
  anything else is refused with the path of the offending value (``learner.models[0]: ...``).

:func:`decode` reverses it; it checks every tagged array (dtype, shape, tensor type) and raises
:class:`CodecError` on a malformed one.
"""

from __future__ import annotations

import collections
from pathlib import Path
from typing import Any

import numpy as np

from navsim.files import atomic_path

#: marks a dict that stands for a numpy array (a state dict's own keys never look like this)
ARRAY_TAG = "__navsim_ndarray__"
_NUMERIC_KINDS = "biufc"  # bool, signed, unsigned, float, complex
_SCALARS = (type(None), bool, int, float, complex, str, bytes)


class CodecError(ValueError):
    """A value that has no safe plain form (at save time) or a malformed tagged array (at load time)."""


def _torch():
    import torch

    return torch


def encode(obj: Any, path: str = "checkpoint") -> Any:
    """``obj`` with numpy arrays as tagged tensors and numpy scalars as Python scalars (see the module doc)."""
    torch = _torch()
    if isinstance(obj, np.ndarray):
        return _encode_array(obj, path)
    if isinstance(obj, np.generic):
        value = obj.item()
        if type(value) not in _SCALARS:
            raise CodecError(f"{path}: numpy scalar of dtype {obj.dtype} has no plain form that loads safely")
        return value
    if type(obj) in _SCALARS:
        return obj
    if isinstance(obj, torch.Tensor):
        if type(obj) not in (torch.Tensor, torch.nn.Parameter):
            raise CodecError(f"{path}: tensor subclass {type(obj).__name__} cannot be stored safely")
        return obj
    if isinstance(obj, (torch.Size, torch.dtype, torch.device)):
        return obj
    if type(obj) in (dict, collections.OrderedDict):
        if ARRAY_TAG in obj:
            raise CodecError(f"{path}: the key {ARRAY_TAG!r} is reserved for encoded arrays")
        out = type(obj)()
        for key, value in obj.items():
            key = encode(key, f"{path} key")
            if isinstance(key, (dict, list, torch.Tensor)):
                raise CodecError(f"{path}: unhashable key of type {type(key).__name__}")
            out[key] = encode(value, f"{path}[{key!r}]")
        return out
    if type(obj) is list:
        return [encode(v, f"{path}[{i}]") for i, v in enumerate(obj)]
    if type(obj) is tuple:
        return tuple(encode(v, f"{path}[{i}]") for i, v in enumerate(obj))
    raise CodecError(f"{path}: an object of type {type(obj).__module__}.{type(obj).__qualname__} cannot be "
                     f"stored in a checkpoint safely (only tensors, numpy arrays and plain Python data can)")


def _encode_array(arr: np.ndarray, path: str) -> dict:
    dtype = arr.dtype
    head = {ARRAY_TAG: 1, "dtype": dtype.str, "shape": list(arr.shape)}
    if dtype.kind in "US":
        return {**head, "items": arr.ravel().tolist()}
    if dtype.kind not in _NUMERIC_KINDS or dtype.fields is not None or dtype.subdtype is not None:
        raise CodecError(f"{path}: numpy array of dtype {dtype} cannot be stored safely (only bool, integer, float, "
                         f"complex and string arrays can)")
    native = np.asarray(arr, dtype=dtype.newbyteorder("="), order="C")  # keeps 0-d arrays 0-d
    if not native.flags.writeable:  # torch.from_numpy shares the memory and wants it writable
        native = native.copy()
    return {**head, "data": _torch().from_numpy(native)}


def decode(obj: Any, path: str = "checkpoint") -> Any:
    """Reverse :func:`encode`: tagged dicts become numpy arrays again."""
    torch = _torch()
    if type(obj) in (dict, collections.OrderedDict):
        if ARRAY_TAG in obj:
            return _decode_array(obj, path)
        out = type(obj)()
        for key, value in obj.items():
            out[key] = decode(value, f"{path}[{key!r}]")
        return out
    if type(obj) is list:
        return [decode(v, f"{path}[{i}]") for i, v in enumerate(obj)]
    if type(obj) is tuple:
        return tuple(decode(v, f"{path}[{i}]") for i, v in enumerate(obj))
    if type(obj) in _SCALARS or isinstance(obj, (torch.Tensor, torch.Size, torch.dtype, torch.device)):
        return obj
    raise CodecError(f"{path}: unexpected {type(obj).__name__} in a checkpoint")


def _decode_array(tagged: dict, path: str) -> np.ndarray:
    torch = _torch()
    try:
        dtype = np.dtype(tagged["dtype"])
        shape = tuple(int(n) for n in tagged["shape"])
    except (KeyError, TypeError, ValueError) as exc:
        raise CodecError(f"{path}: malformed encoded array ({exc})") from None
    if any(n < 0 for n in shape):
        raise CodecError(f"{path}: malformed encoded array (shape {shape})")
    if dtype.kind in "US":
        items = tagged.get("items")
        expected = (str if dtype.kind == "U" else bytes)
        if type(items) is not list or not all(type(s) is expected for s in items) or len(items) != _size(shape):
            raise CodecError(f"{path}: malformed encoded {dtype} array")
        return np.array(items, dtype=dtype).reshape(shape)
    if dtype.kind not in _NUMERIC_KINDS or dtype.fields is not None or dtype.subdtype is not None:
        raise CodecError(f"{path}: encoded array of unsupported dtype {dtype}")
    data = tagged.get("data")
    native = dtype.newbyteorder("=")
    if not isinstance(data, torch.Tensor) or tuple(data.shape) != shape:
        raise CodecError(f"{path}: malformed encoded array (expected a tensor of shape {shape})")
    out = data.detach().cpu().contiguous().numpy()
    if out.dtype != native:
        raise CodecError(f"{path}: encoded array holds a {data.dtype} tensor, expected {dtype}")
    return out if native == dtype else out.astype(dtype)


def _size(shape: tuple[int, ...]) -> int:
    n = 1
    for k in shape:
        n *= k
    return n


def save(path: str | Path, payload: Any) -> None:
    """``torch.save(encode(payload))`` atomically (temporary file + rename): a crash mid-write never destroys the
    file that was there."""
    torch = _torch()
    path = Path(path)
    encoded = encode(payload)  # refuses before anything is written
    with atomic_path(path) as tmp:
        torch.save(encoded, tmp)
