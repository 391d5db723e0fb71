"""Input validation shared by the dynamics modules.

Every check raises :class:`ValueError` (or :class:`TypeError`) whose message names
the offending argument and says what is wrong, so that a bad model never turns
into a silently wrong answer.
"""
from __future__ import annotations

from typing import Any

import numpy as np


def as_float_array(value: Any, name: str, *, ndim: int | None = None, shape: tuple | None = None) -> np.ndarray:
    """Return ``value`` as a finite float64 array, checking its rank and shape.

    ``shape`` entries of ``None`` match any length.
    """
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise TypeError(f"{name}: cannot be converted to a float array ({exc})") from None
    if ndim is not None and arr.ndim != ndim:
        raise ValueError(f"{name}: expected a {ndim}-D array, got shape {arr.shape}")
    if shape is not None:
        if arr.ndim != len(shape) or any(s is not None and s != a for s, a in zip(shape, arr.shape)):
            want = "(" + ", ".join("any" if s is None else str(s) for s in shape) + ")"
            raise ValueError(f"{name}: expected shape {want}, got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        bad = np.argwhere(~np.isfinite(arr))[0]
        raise ValueError(f"{name}: contains NaN or Inf (first at index {tuple(int(i) for i in bad)})")
    return arr


def square(value: Any, name: str, n: int | None = None) -> np.ndarray:
    """A finite square matrix (n, n)."""
    arr = as_float_array(value, name, ndim=2)
    if arr.shape[0] != arr.shape[1]:
        raise ValueError(f"{name}: must be square, got shape {arr.shape}")
    if n is not None and arr.shape[0] != n:
        raise ValueError(f"{name}: expected shape ({n}, {n}), got {arr.shape}")
    return arr


def symmetric(value: Any, name: str, n: int | None = None, rtol: float = 1e-9) -> np.ndarray:
    """A finite symmetric matrix; returned exactly symmetrised."""
    arr = square(value, name, n)
    scale = max(float(np.max(np.abs(arr))), np.finfo(float).tiny)
    asym = float(np.max(np.abs(arr - arr.T))) / scale
    if asym > rtol:
        raise ValueError(f"{name}: not symmetric (max |A - A^T| / max |A| = {asym:.3g} > {rtol:g})")
    return 0.5 * (arr + arr.T)


def positive_definite(arr: np.ndarray, name: str, *, semi: bool = False, rtol: float = 1e-10) -> np.ndarray:
    """Check that a symmetric matrix is positive (semi-)definite; return its eigenvalues."""
    if arr.size == 0:
        return np.zeros(0)
    w = np.linalg.eigvalsh(arr)
    scale = max(float(np.max(np.abs(w))), np.finfo(float).tiny)
    if semi:
        if w[0] < -rtol * scale:
            raise ValueError(f"{name}: not positive semi-definite (smallest eigenvalue {w[0]:.6g}, largest {w[-1]:.6g})")
    elif w[0] <= rtol * scale:
        raise ValueError(f"{name}: not positive definite (smallest eigenvalue {w[0]:.6g}, largest {w[-1]:.6g})")
    return w


def vector(value: Any, name: str, n: int | None = None) -> np.ndarray:
    """A finite 1-D float array, optionally of length n (a scalar is broadcast to n)."""
    arr = np.asarray(value, dtype=float)
    if arr.ndim == 0 and n is not None:
        arr = np.full(n, float(arr))
    arr = as_float_array(arr, name, ndim=1)
    if n is not None and arr.shape[0] != n:
        raise ValueError(f"{name}: expected length {n}, got {arr.shape[0]}")
    return arr


def positive_scalar(value: Any, name: str) -> float:
    """A finite float > 0."""
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise TypeError(f"{name}: must be a number, got {value!r}") from None
    if not np.isfinite(x) or x <= 0.0:
        raise ValueError(f"{name}: must be finite and > 0, got {value!r}")
    return x


def index_array(value: Any, name: str, n: int) -> np.ndarray:
    """Distinct integer indices into range(n)."""
    arr = np.asarray(value)
    if arr.ndim != 1 or arr.size == 0:
        raise ValueError(f"{name}: expected a non-empty 1-D sequence of DOF indices, got shape {arr.shape}")
    if not np.issubdtype(arr.dtype, np.integer):
        if np.issubdtype(arr.dtype, np.floating) and np.all(arr == np.round(arr)):
            arr = arr.astype(int)
        else:
            raise TypeError(f"{name}: indices must be integers, got dtype {arr.dtype}")
    arr = arr.astype(np.intp)
    bad = arr[(arr < 0) | (arr >= n)]
    if bad.size:
        raise ValueError(f"{name}: index {int(bad[0])} out of range for {n} DOFs (valid 0..{n - 1})")
    uniq, counts = np.unique(arr, return_counts=True)
    if np.any(counts > 1):
        raise ValueError(f"{name}: repeated index {int(uniq[counts > 1][0])}")
    return arr
