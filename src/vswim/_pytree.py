"""Immutable pytree dataclasses whose constructor may validate.

JAX rebuilds pytrees with placeholder leaves (tracers, ``None``, sentinels) during
transformations. Registering the class with ``tree_unflatten`` bypassing ``__init__`` keeps
validation in ``__post_init__`` for user-facing construction only. Fields declared with
``static_field()`` (strings, integers, tuples of names) are part of the tree structure, so that
``jit`` treats them as compile-time constants.
"""

from __future__ import annotations

import dataclasses
from typing import Any, TypeVar, cast, dataclass_transform

import jax

T = TypeVar("T")


def static_field(**kwargs: Any) -> Any:
    """A dataclass field that is part of the pytree's structure rather than a leaf."""
    return dataclasses.field(metadata={"static": True}, **kwargs)


@dataclass_transform(frozen_default=True, field_specifiers=(dataclasses.field, static_field))
def pytree_dataclass(cls: type[T]) -> type[T]:
    """Freeze ``cls`` as a dataclass; register its fields as leaves (or static, see above)."""
    cls = dataclasses.dataclass(frozen=True, eq=False)(cls)
    fields = dataclasses.fields(cast(Any, cls))
    leaves = tuple(f.name for f in fields if not f.metadata.get("static", False))
    static = tuple(f.name for f in fields if f.metadata.get("static", False))

    def flatten_with_keys(obj: Any):
        aux = tuple(getattr(obj, n) for n in static)
        return [(jax.tree_util.GetAttrKey(n), getattr(obj, n)) for n in leaves], aux

    def flatten(obj: Any):
        return [getattr(obj, n) for n in leaves], tuple(getattr(obj, n) for n in static)

    def unflatten(aux: tuple, children: Any) -> Any:
        obj = object.__new__(cls)
        for name, value in zip(leaves, children, strict=True):
            object.__setattr__(obj, name, value)
        for name, value in zip(static, aux, strict=True):
            object.__setattr__(obj, name, value)
        return obj

    jax.tree_util.register_pytree_with_keys(cls, flatten_with_keys, unflatten, flatten)
    return cls
