"""Immutable pytree dataclasses whose constructor may validate.

JAX rebuilds pytrees with placeholder leaves (tracers, ``None``, sentinels) during
transformations. Registering the class with ``tree_unflatten`` bypassing ``__init__`` keeps
validation in ``__post_init__`` for user-facing construction only.
"""

from __future__ import annotations

import dataclasses
from typing import Any, TypeVar

import jax

T = TypeVar("T")


def pytree_dataclass(cls: type[T]) -> type[T]:
    """Freeze ``cls`` as a dataclass and register every field as a pytree leaf."""
    cls = dataclasses.dataclass(frozen=True, eq=False)(cls)
    names = tuple(f.name for f in dataclasses.fields(cls))

    def flatten_with_keys(obj: Any):
        return [(jax.tree_util.GetAttrKey(n), getattr(obj, n)) for n in names], None

    def flatten(obj: Any):
        return [getattr(obj, n) for n in names], None

    def unflatten(_aux: None, children: Any) -> Any:
        obj = object.__new__(cls)
        for name, value in zip(names, children, strict=True):
            object.__setattr__(obj, name, value)
        return obj

    jax.tree_util.register_pytree_with_keys(cls, flatten_with_keys, unflatten, flatten)
    return cls
