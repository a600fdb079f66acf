"""Input checks shared by the public entry points.

Value checks run only on concrete inputs: under ``jit``/``vmap`` the values are tracers and the
caller is responsible (``SwimResult.clearance`` reports feasibility inside transformations).
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable, Sequence
from typing import Any, TypeVar

import jax
import jax.numpy as jnp
import numpy as np
from jax.typing import ArrayLike

F = TypeVar("F", bound=Callable[..., Any])

#: What the constructors take for a float parameter: a number, an array or nested sequences
#: of numbers (stored as float64 arrays).
Real = ArrayLike | Sequence[Any]


class ParameterError(ValueError):
    """A parameter is out of its allowed range or ill posed; ``parameter`` names it as the
    library does (``"rho"``, ``"Phi_bounds"``, ``"hydro"``), so that a caller (the config
    loader) can point at its own name for it without reading the message."""

    def __init__(self, parameter: str, message: str) -> None:
        super().__init__(message)
        self.parameter = parameter


class ParameterTypeError(TypeError):
    """A parameter has the wrong type; ``parameter`` names it (see :class:`ParameterError`)."""

    def __init__(self, parameter: str, message: str) -> None:
        super().__init__(message)
        self.parameter = parameter


class PrecisionError(RuntimeError):
    """JAX's 64-bit mode is off: the drift is a 1e-6 fraction of what is averaged, so noise."""


def require_x64(entry_point: str) -> None:
    """Raise :class:`PrecisionError` unless ``jax_enable_x64`` is on."""
    if not jax.config.read("jax_enable_x64"):
        raise PrecisionError(
            f"{entry_point} needs float64 but JAX's x64 mode is off. Set JAX_ENABLE_X64=1 or call "
            "jax.config.update('jax_enable_x64', True) before JAX creates its first array "
            "(at eps = delta = 1e-3 the drift is a 1e-6 fraction of the velocity it averages, "
            "so single precision returns noise)."
        )


def needs_x64(function: F) -> F:
    """Decorate a public function so that it raises :class:`PrecisionError` without x64."""

    @functools.wraps(function)
    def checked(*args: Any, **kwargs: Any) -> Any:
        require_x64(f"vswim.{function.__module__.rpartition('.')[2]}.{function.__name__}")
        return function(*args, **kwargs)

    return checked  # type: ignore[return-value]


def is_concrete(x: Any) -> bool:
    """True when ``x`` holds actual numbers rather than a JAX tracer."""
    return not isinstance(x, jax.core.Tracer)


def as_float64(name: str, value: Any) -> jax.Array:
    """Convert ``value`` to a float64 array, naming ``name`` if it is not a real number array."""
    if isinstance(value, jax.core.Tracer):
        return value.astype(jnp.float64) if jnp.issubdtype(value.dtype, jnp.number) else value
    if isinstance(value, (bool, np.bool_)):
        raise ParameterTypeError(name, f"{name} must be a real number, got the boolean {value!r}")
    try:
        arr = np.asarray(value)
    except Exception as err:  # pragma: no cover - numpy's own message is appended
        raise ParameterTypeError(name, f"{name} must be a real number, got {value!r}") from err
    if arr.dtype == object or not (
        np.issubdtype(arr.dtype, np.integer) or np.issubdtype(arr.dtype, np.floating)
    ):
        raise ParameterTypeError(
            name, f"{name} must be a real number, got {value!r} of type {type(value).__name__}"
        )
    if not np.all(np.isfinite(arr)):
        raise ParameterError(name, f"{name} must be finite, got {value!r}")
    return jnp.asarray(arr, dtype=jnp.float64)


def check_range(
    name: str,
    value: jax.Array,
    *,
    low: float | None = None,
    high: float | None = None,
    low_open: bool = True,
    high_open: bool = True,
) -> None:
    """Raise :class:`ParameterError` naming ``name`` and the allowed interval if a concrete
    value is out."""
    if not is_concrete(value):
        return
    arr = np.asarray(value)
    ok = np.ones(arr.shape, dtype=bool)
    if low is not None:
        ok &= arr > low if low_open else arr >= low
    if high is not None:
        ok &= arr < high if high_open else arr <= high
    if not np.all(ok):
        left = "(" if low_open else "["
        right = ")" if high_open else "]"
        lo = "-inf" if low is None else _fmt(low)
        hi = "inf" if high is None else _fmt(high)
        bad = arr[~ok].ravel()[0] if arr.ndim else arr
        raise ParameterError(
            name, f"{name} must lie in {left}{lo}, {hi}{right}, got {float(bad)!r}"
        )


def _fmt(x: float) -> str:
    if x == math.pi:
        return "pi"
    if float(x).is_integer():
        return str(int(x))
    return repr(float(x))
