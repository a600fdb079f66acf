"""A robot described by data: spheres, the arms between them forming a tree, and which arm
lengths and joint angles the stroke drives (docs/model.md §5, "Trees of spheres").

Sphere 0, the root, is the body origin; the body axis is ``x``. Each arm ``j = 1 ... n - 1``
(numbered in the order of ``arms``, 1-based) is a pair ``(parent, child)`` of sphere indices,
``parent`` nearer sphere 0, so that every sphere but 0 hangs from exactly one arm. Arm ``j`` has
a length ``l_j`` and an angle ``phi_j``: for an arm leaving sphere 0 the angle of its direction
from the body axis ``x``, for any other arm the angle of its direction from that of its parent
arm (the arm ending at its parent sphere), counter-clockwise, or clockwise for the arms listed
in ``clockwise``. Walking the tree from sphere 0,

    b_child = b_parent + l_j (cos d_j, sin d_j),   d_j = d_parent-arm + s_j phi_j

(``d = 0`` above sphere 0, ``s_j = -1`` for a clockwise arm, else ``+1``). The stroke drives the
coordinates listed in ``driven`` (each the length or the angle of one arm), in that order: the
shape ``q`` has one entry per driven coordinate, with mean ``q0`` their rest values; the other
lengths and angles stay at rest. The steering V is the tree ``arms = ((0, 1), (0, 2))`` with
arm 2 clockwise, driving ``l1, l2, phi1, phi2``; a linear chain is the path
``((0, 1), (1, 2), ...)`` with rest angles 0, driving every length.

The rest lengths are normalised to mean 1 (so that ``eps`` and ``delta`` keep their meaning, as
for :class:`~vswim.LinearRobot`) and the drag radii to mean 1; the physical radii are
``a = (2 delta / 3) R``. The force balance is the general ``2n x 2n`` one of
:mod:`vswim.balance`.
"""

from __future__ import annotations

import functools
import itertools
import json
import math
import re
from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING, Any, ClassVar, NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from vswim._checks import (
    ParameterError,
    ParameterTypeError,
    Real,
    as_float64,
    check_range,
    is_concrete,
    require_x64,
)
from vswim._pytree import pytree_dataclass, static_field
from vswim.robots.base import Robot, describe_config_value, register
from vswim.robots.linear import _normalised_to_mean_one

__all__ = ["TreeRobot"]

#: The kinds of coordinate the stroke may drive, and the prefix of their shape names.
COORDINATES: Mapping[str, str] = {"length": "l", "angle": "phi"}

_TWO_PI = 2.0 * math.pi
#: A ray at a sphere: an arm leaving it (its index), or the arm it hangs from (``_BACK``).
_BACK = -1


class _Topology(NamedTuple):
    """What the arms of a (valid) tree imply, computed once per tuple of arms.

    Attributes:
        order: the arm indices, each after the arm its parent sphere hangs from (breadth first
            from sphere 0).
        parent_arm: for each sphere, the index of the arm it hangs from (``-1`` for sphere 0).
        leaving: for each sphere, the indices of the arms leaving it.
    """

    order: tuple[int, ...]
    parent_arm: tuple[int, ...]
    leaving: tuple[tuple[int, ...], ...]


@functools.lru_cache(maxsize=256)
def _topology(arms: tuple[tuple[int, int], ...]) -> _Topology:
    n = len(arms) + 1
    parent_arm = [-1] * n
    leaving: list[list[int]] = [[] for _ in range(n)]
    for j, (parent, child) in enumerate(arms):
        parent_arm[child] = j
        leaving[parent].append(j)
    order: list[int] = []
    spheres = [0]
    while spheres:
        sphere = spheres.pop(0)
        for j in leaving[sphere]:
            order.append(j)
            spheres.append(arms[j][1])
    return _Topology(tuple(order), tuple(parent_arm), tuple(map(tuple, leaving)))


def _pair_text(pair: Any) -> str:
    try:
        return json.dumps([int(x) for x in pair])
    except (TypeError, ValueError):
        return repr(pair)


def _is_index(x: Any) -> bool:
    return isinstance(x, (int, np.integer)) and not isinstance(x, (bool, np.bool_))


def _checked_arms(arms: Any, n: int) -> tuple[tuple[int, int], ...]:
    """``arms`` as a tuple of ``(parent, child)`` int pairs, refused unless they form a tree
    spanning the ``n`` spheres, rooted at sphere 0 and directed away from it."""
    if isinstance(arms, (str, bytes)) or not isinstance(arms, (Sequence, np.ndarray)):
        raise ParameterTypeError(
            "arms",
            "arms must be a sequence of (parent, child) pairs of sphere indices, got "
            f"{type(arms).__name__}",
        )
    pairs: list[tuple[int, int]] = []
    for j, pair in enumerate(arms):
        entries = list(pair) if isinstance(pair, (Sequence, np.ndarray)) else None
        if entries is None or len(entries) != 2 or not all(map(_is_index, entries)):
            raise ParameterTypeError(
                "arms",
                f"arms must be (parent, child) pairs of sphere indices (integers); arm {j + 1} "
                f"(arms[{j}]) is {pair!r}",
            )
        pairs.append((int(entries[0]), int(entries[1])))
    if len(pairs) != n - 1:
        raise ParameterError(
            "arms",
            f"arms must list n - 1 = {n - 1} arms for the {n} spheres of radii (a tree joins n "
            f"spheres by n - 1 arms), got {len(pairs)}",
        )
    for j, (parent, child) in enumerate(pairs):
        where = f"arm {j + 1} (arms[{j}] = {_pair_text((parent, child))})"
        for sphere in (parent, child):
            if not 0 <= sphere < n:
                raise ParameterError(
                    "arms",
                    f"{where} names sphere {sphere}, which does not exist: the spheres are 0 "
                    f"to {n - 1}, one per radius",
                )
        if parent == child:
            raise ParameterError("arms", f"{where} joins sphere {parent} to itself")
        if child == 0:
            raise ParameterError(
                "arms",
                f"{where} ends at sphere 0, the root (the body origin, which hangs from no "
                "arm): write each arm as (parent, child), the parent nearer sphere 0",
            )
    hangs: dict[int, int] = {}
    for j, (_, child) in enumerate(pairs):
        if child in hangs:
            i = hangs[child]
            raise ParameterError(
                "arms",
                f"sphere {child} hangs from two arms, arm {i + 1} (arms[{i}] = "
                f"{_pair_text(pairs[i])}) and arm {j + 1} (arms[{j}] = {_pair_text(pairs[j])}): "
                "in a tree every sphere but 0 is the child of exactly one arm (two arms "
                "ending at one sphere close a cycle)",
            )
        hangs[child] = j
    # n - 1 arms ending at n - 1 distinct spheres other than 0: each sphere but 0 has one
    # parent, and the tree is connected unless following the parents runs in a cycle
    parent_of = {child: parent for parent, child in pairs}
    for start in range(1, n):
        path = [start]
        while path[-1] != 0 and len(path) <= n:
            path.append(parent_of[path[-1]])
        if path[-1] != 0:
            cycle = sorted(set(path[path.index(path[-1]) :]))
            raise ParameterError(
                "arms",
                f"the arms between spheres {', '.join(map(str, cycle))} form a cycle not "
                "connected to sphere 0: every sphere must be reachable from sphere 0 along the "
                "arms, each arm written as (parent, child)",
            )
    return tuple(pairs)


def _arm_numbers(name: str, values: Any, arms: int) -> tuple[int, ...]:
    """``clockwise``: distinct arm numbers from 1 to ``arms``, sorted."""
    if isinstance(values, (str, bytes)) or not isinstance(values, (Sequence, np.ndarray)):
        raise ParameterTypeError(
            name, f"{name} must be a sequence of arm numbers (1 to {arms}), got {values!r}"
        )
    numbers: list[int] = []
    for i, value in enumerate(values):
        if not _is_index(value):
            raise ParameterTypeError(
                name, f"{name} must hold arm numbers (integers); {name}[{i}] is {value!r}"
            )
        if not 1 <= value <= arms:
            raise ParameterError(
                name,
                f"{name}[{i}] = {int(value)}: arm {int(value)} does not exist; the arms are "
                f"numbered 1 to {arms}, in the order of arms",
            )
        if int(value) in numbers:
            raise ParameterError(name, f"{name} lists arm {int(value)} twice")
        numbers.append(int(value))
    return tuple(sorted(numbers))


_COORDINATE = re.compile(r"\s*([A-Za-z]+)\s*(\S+)\s*")


def _checked_driven(driven: Any, arms: int) -> tuple[tuple[str, int], ...]:
    """``driven`` as ``(kind, arm)`` pairs: each entry ``"length J"``, ``"angle J"`` or a pair
    ``(kind, J)``, ``J`` an arm number from 1 to ``arms``, each coordinate once."""
    allowed = ", ".join(json.dumps(k) for k in COORDINATES)
    form = f'"length J" or "angle J" (or a pair ("length", J)) with J an arm number, 1 to {arms}'
    if isinstance(driven, (str, bytes)) or not isinstance(driven, (Sequence, np.ndarray)):
        raise ParameterTypeError(
            "driven",
            f"driven must be a sequence of coordinates, each {form}, got {driven!r}",
        )
    out: list[tuple[str, int]] = []
    for i, entry in enumerate(driven):
        text = json.dumps(entry) if isinstance(entry, str) else repr(entry)
        where = f"driven[{i}] = {text}"
        if isinstance(entry, str):
            match = _COORDINATE.fullmatch(entry)
            if match is None or not match.group(2).lstrip("+-").isdigit():
                raise ParameterError("driven", f"{where}: must be {form}")
            kind, arm = match.group(1), int(match.group(2))
        elif (
            isinstance(entry, (Sequence, np.ndarray))
            and len(entry) == 2
            and isinstance(entry[0], str)
            and _is_index(entry[1])
        ):
            kind, arm = entry[0], int(entry[1])
        else:
            raise ParameterTypeError("driven", f"{where}: must be {form}")
        if kind not in COORDINATES:
            raise ParameterError(
                "driven", f"{where}: {json.dumps(kind)} is not a kind of coordinate ({allowed})"
            )
        if not 1 <= arm <= arms:
            raise ParameterError(
                "driven",
                f"{where}: arm {arm} does not exist; the arms are numbered 1 to {arms}, in the "
                "order of arms",
            )
        if (kind, arm) in out:
            first = out.index((kind, arm))
            raise ParameterError(
                "driven", f"{where} repeats driven[{first}]: each coordinate is driven once"
            )
        out.append((kind, arm))
    if not out:
        raise ParameterError(
            "driven", f"driven must name at least one coordinate to drive, each {form}"
        )
    return tuple(out)


@register
@pytree_dataclass
class TreeRobot(Robot):
    """A planar robot of ``n >= 2`` spheres joined by ``n - 1`` arms forming a tree, described
    by data (see the module docstring for the conventions).

    Args:
        radii: the sphere radii ``(R_0, ..., R_{n-1})``, shape ``(n,)``, in any unit;
            normalised to mean 1 (physical radii ``a = (2 delta / 3) R`` in units of ``L``).
            Their number ``n`` is static; their values are pytree leaves.
        arms: the arms, ``n - 1`` pairs ``(parent, child)`` of sphere indices forming a tree
            rooted at sphere 0, each parent nearer sphere 0; arm ``j`` (1-based) is
            ``arms[j - 1]``. Static.
        driven: the coordinates the stroke drives, in the order of the rows of its
            :class:`~vswim.FourierStroke`: each ``"length J"`` or ``"angle J"`` (or a pair
            ``("length", J)``), ``J`` an arm number. Static.
        rest_lengths: the rest arm lengths, shape ``(n - 1,)``, in any unit; normalised to
            mean 1 (units of ``L``). Default all 1. Pytree leaves.
        rest_angles: the rest angles of the arms, radians, shape ``(n - 1,)``: from the body
            axis for an arm leaving sphere 0, from the direction of the parent arm otherwise.
            Default all 0 (every arm straight on from its parent). Pytree leaves.
        clockwise: the arm numbers whose angle is measured clockwise (default none). Static.
        delta: ``3 R_char / (2 L) > 0``.

    Raises:
        ParameterError: naming ``radii`` (fewer than 2, not positive), ``arms`` (not ``n - 1``
            pairs, a sphere that does not exist, a self-loop, an arm ending at sphere 0, a
            sphere hanging from two arms, a cycle), ``driven`` (an unknown kind, an arm that
            does not exist, a coordinate listed twice, none), ``clockwise``, ``rest_lengths``
            (not ``n - 1`` of them, not positive, two spheres joined by an arm overlapping at
            rest), ``rest_angles`` (not ``n - 1`` of them, two arms at a sphere in one direction
            at rest, two spheres not joined by an arm overlapping at rest) or ``delta``.
    """

    radii: jax.Array
    arms: tuple[tuple[int, int], ...] = static_field()
    driven: tuple[tuple[str, int], ...] = static_field()
    rest_lengths: jax.Array = None  # type: ignore[assignment]
    rest_angles: jax.Array = None  # type: ignore[assignment]
    clockwise: tuple[int, ...] = static_field(default=())
    delta: jax.Array = 0.01  # type: ignore[assignment]

    kind = "tree"
    title = "tree robot"
    sphere_roles: ClassVar[Mapping[int, str]] = {0: "root"}
    parameter_ndim: ClassVar[Mapping[str, int]] = {
        "radii": 1, "rest_lengths": 1, "rest_angles": 1,
    }  # fmt: skip

    if TYPE_CHECKING:  # the constructor takes sequences and any real numbers

        def __init__(
            self,
            radii: Real,
            arms: Sequence[Sequence[int]],
            driven: Sequence[str | tuple[str, int]],
            rest_lengths: Real | None = None,
            rest_angles: Real | None = None,
            clockwise: Sequence[int] = (),
            delta: Real = 0.01,
        ) -> None: ...

    def __post_init__(self) -> None:
        require_x64("vswim.TreeRobot")
        radii = as_float64("radii", self.radii)
        if radii.ndim != 1 or radii.shape[0] < 2:
            raise ParameterError(
                "radii",
                "radii must be a vector of n >= 2 sphere radii (shape (n,)), "
                f"got shape {radii.shape}",
            )
        n = radii.shape[0]
        object.__setattr__(self, "arms", _checked_arms(self.arms, n))
        object.__setattr__(self, "driven", _checked_driven(self.driven, n - 1))
        object.__setattr__(self, "clockwise", _arm_numbers("clockwise", self.clockwise, n - 1))
        per_arm = {"rest_lengths": 1.0, "rest_angles": 0.0}
        for name, default in per_arm.items():
            value = getattr(self, name)
            value = jnp.full(n - 1, default) if value is None else as_float64(name, value)
            if value.shape != (n - 1,):
                raise ParameterError(
                    name,
                    f"{name} must have n - 1 = {n - 1} entries (shape ({n - 1},)), one per arm, "
                    f"got shape {value.shape}",
                )
            object.__setattr__(self, name, value)
        object.__setattr__(self, "delta", as_float64("delta", self.delta))
        check_range("delta", self.delta, low=0.0)
        check_range("radii", radii, low=0.0)
        check_range("rest_lengths", self.rest_lengths, low=0.0)
        object.__setattr__(self, "radii", _normalised_to_mean_one("radii", radii, "radii"))
        lengths = _normalised_to_mean_one("rest_lengths", self.rest_lengths, "rest lengths")
        object.__setattr__(self, "rest_lengths", lengths)
        if all(is_concrete(x) for x in jax.tree_util.tree_leaves(self)):
            self._check_rest()

    def _check_rest(self) -> None:
        """Refuse a rest shape with two arms at a sphere in one direction, or two spheres
        overlapping (concrete values only)."""
        q0 = self.reference_shape()
        for sphere, ray_a, ray_b, margin in self._ray_margins(q0, driven_only=False):
            if float(margin) <= 0.0:
                arms = [f"arm {j + 1}" for j in (ray_a, ray_b) if j != _BACK]
                if _BACK in (ray_a, ray_b):
                    what = (
                        f"{arms[0]} folds back onto the arm sphere {sphere} hangs from (arm "
                        f"{self._topology.parent_arm[sphere] + 1}): a joint angle of pi"
                    )
                else:
                    what = f"{' and '.join(arms)} leave sphere {sphere} in the same direction"
                raise ParameterError(
                    "rest_angles", f"rest_angles must keep the arms apart at rest: {what}"
                )
        b = np.asarray(self.body_positions(q0))
        a = np.asarray(self.physical_radii())
        joined = {frozenset(pair): j for j, pair in enumerate(self.arms)}
        for nu, mu in itertools.combinations(range(b.shape[0]), 2):
            distance = float(np.hypot(*(b[mu] - b[nu])))
            if distance - a[nu] - a[mu] <= 0:
                arm = joined.get(frozenset((nu, mu)))
                key = "rest_lengths" if arm is not None else "rest_angles"
                fix = (
                    f"lengthen arm {arm + 1}" if arm is not None else "open the angles between them"
                )
                raise ParameterError(
                    key,
                    f"{key} make spheres {nu} and {mu} overlap at rest: their centres are "
                    f"{distance:.4g} apart, a_{nu} + a_{mu} = {a[nu] + a[mu]:.4g} (a = "
                    "(2 delta / 3) R with the radii normalised to mean 1, the rest lengths to "
                    f"mean 1); {fix} or reduce delta",
                )

    # ---- structure ------------------------------------------------------------------------

    @property
    def _topology(self) -> _Topology:
        return _topology(self.arms)

    @property
    def sphere_count(self) -> int:
        """The number ``n`` of spheres (static)."""
        return len(self.arms) + 1

    @property
    def shape_names(self) -> tuple[str, ...]:  # type: ignore[override]
        """``"l{J}"`` for the length of arm ``J``, ``"phi{J}"`` for its angle, in the order of
        ``driven``."""
        return tuple(f"{COORDINATES[kind]}{arm}" for kind, arm in self.driven)

    @property
    def shape_labels(self) -> tuple[str, ...]:  # type: ignore[override]
        """``"$l_{J}$"``, ``"$\\phi_{J}$"``."""
        symbol = {"length": "l", "angle": r"\phi"}
        return tuple(f"${symbol[kind]}_{{{arm}}}$" for kind, arm in self.driven)

    @property
    def shape_units(self) -> tuple[str, ...]:  # type: ignore[override]
        """``$L$`` for a length, ``rad`` for an angle."""
        return tuple(r"$L$" if kind == "length" else "rad" for kind, _ in self.driven)

    @property
    def arm_pairs(self) -> tuple[tuple[int, int], ...]:  # type: ignore[override]
        """The ``(parent, child)`` pairs of ``arms``."""
        return self.arms

    # ---- geometry -------------------------------------------------------------------------

    def drag_radii(self) -> jax.Array:
        """The radii normalised to mean 1, shape ``(n,)``."""
        return self.radii

    def reference_shape(self) -> jax.Array:
        """The rest values of the driven coordinates, in the order of ``driven``."""
        rest = {"length": self.rest_lengths, "angle": self.rest_angles}
        return jnp.stack([rest[kind][arm - 1] for kind, arm in self.driven])

    def _coordinates(self, q: jax.Array) -> tuple[list[jax.Array], list[jax.Array]]:
        """Every arm's length and angle (in its own sense) at shape ``q``."""
        lengths = [self.rest_lengths[j] for j in range(len(self.arms))]
        angles = [self.rest_angles[j] for j in range(len(self.arms))]
        for i, (kind, arm) in enumerate(self.driven):
            (lengths if kind == "length" else angles)[arm - 1] = q[i]
        return lengths, angles

    def _signs(self) -> list[float]:
        return [-1.0 if j + 1 in self.clockwise else 1.0 for j in range(len(self.arms))]

    def body_positions(self, q: jax.Array) -> jax.Array:
        """The sphere centres, shape ``(n, 2)``, by walking the tree from sphere 0:
        ``b_child = b_parent + l_j (cos d_j, sin d_j)``, ``d_j = d_parent-arm + s_j phi_j``."""
        lengths, angles = self._coordinates(q)
        signs, top = self._signs(), self._topology
        zero = jnp.zeros_like(lengths[0])
        centres: dict[int, tuple[jax.Array, jax.Array]] = {0: (zero, zero)}
        direction: dict[int, jax.Array] = {}
        for j in top.order:
            parent, child = self.arms[j]
            d = signs[j] * angles[j]
            if parent != 0:
                d = direction[top.parent_arm[parent]] + d
            direction[j] = d
            x, y = centres[parent]
            centres[child] = (x + lengths[j] * jnp.cos(d), y + lengths[j] * jnp.sin(d))
        return jnp.stack([jnp.stack(centres[k]) for k in range(self.sphere_count)])

    def arm_lengths(self, q: jax.Array) -> jax.Array:
        """The length of every arm, in the order of ``arms``."""
        return jnp.stack(self._coordinates(q)[0])

    def _ray_margins(
        self, q: jax.Array, *, driven_only: bool
    ) -> list[tuple[int, int, int, jax.Array]]:
        """``(sphere, ray a, ray b, margin)`` for pairs of rays at a sphere at shape ``q``
        (see :meth:`angle_margin`); with ``driven_only`` only the pairs whose angle the stroke
        moves."""
        _, angles = self._coordinates(q)
        signs, top = self._signs(), self._topology
        moving = {arm - 1 for kind, arm in self.driven if kind == "angle"}
        out = []
        for sphere, leaving in enumerate(top.leaving):
            rays = list(leaving) + ([_BACK] if sphere != 0 else [])
            for a, b in itertools.combinations(rays, 2):
                if driven_only and a not in moving and b not in moving:
                    continue

                def ray(j: int, values: Sequence[jax.Array] | jax.Array) -> jax.Array:
                    return jnp.asarray(math.pi) if j == _BACK else signs[j] * values[j]

                gap = ray(b, angles) - ray(a, angles)
                rest = ray(b, self.rest_angles) - ray(a, self.rest_angles)
                k = jnp.floor(rest / _TWO_PI)
                margin = jnp.minimum(gap - _TWO_PI * k, _TWO_PI * (k + 1.0) - gap)
                out.append((sphere, a, b, margin))
        return out

    def angle_margin(self, q: jax.Array) -> jax.Array:
        """How far the driven angles are from making two arms at a sphere meet, over the shapes
        ``q`` (shape ``(N, m)``), radians; positive where every angle is admissible.

        At each sphere the rays are the arms leaving it and, but at sphere 0, the arm it hangs
        from. Two rays must never point the same way (two arms would cross, or an arm fold back
        onto its parent: a joint angle of ``+-pi``); so the stroke must keep the angle between
        every two rays inside the open interval between the multiples of ``2 pi`` that
        contains its rest value, and the margin is the smallest distance from the ends of
        those intervals, over the pairs of rays the stroke moves (at least one of them a driven
        angle) and the shapes. For the steering V (two arms at the root) it is
        ``min(phi1 + phi2, 2 pi - phi1 - phi2)``; a joint angle between an arm and its parent
        must stay in ``(-pi, pi)`` (for a rest angle there). The body axis is not a ray: an arm
        leaving sphere 0 may turn through it. ``pi / 2`` when the stroke drives no angle."""
        if not any(kind == "angle" for kind, _ in self.driven):
            return jnp.asarray(0.5 * jnp.pi)

        def smallest(shape: jax.Array) -> jax.Array:
            margins = [m for *_, m in self._ray_margins(shape, driven_only=True)]
            return jnp.min(jnp.stack(margins))

        return jnp.min(jax.vmap(smallest)(q))

    # ---- configs --------------------------------------------------------------------------

    def concrete(self) -> TreeRobot:
        """This robot with plain float64 values, not normalised again (as
        :meth:`vswim.LinearRobot.concrete`)."""
        return jax.tree.map(lambda leaf: jnp.asarray(np.asarray(leaf, dtype=float)), self)

    @classmethod
    def config_defaults(cls) -> dict[str, Any]:
        """Najafi & Golestanian's three equal spheres on two arms, both lengths driven;
        ``delta = 0.01``. The rest lengths and angles default to ``()``, which stands for one
        per arm, all 1 and all 0 (a straight chain), whatever the arms; a tree of other than
        three spheres needs ``radii``, ``arms`` and ``driven``."""
        return {
            "delta": 0.01,
            "radii": (1.0, 1.0, 1.0),
            "arms": ((0, 1), (1, 2)),
            "rest_lengths": (),
            "rest_angles": (),
            "clockwise": (),
            "driven": ("length 1", "length 2"),
        }

    @classmethod
    def config_value(cls, key: str, value: Any) -> Any:
        """``arms``: an array of ``[parent, child]`` pairs of integers; ``clockwise``: an array
        of integers; ``driven``: an array of strings such as ``"length 1"``, ``"angle 3"``;
        the others numbers (:meth:`Robot.config_value`). Which values are allowed is checked
        by the constructor."""
        got = describe_config_value(value)
        if key == "arms":
            form = "an array of [parent, child] pairs of sphere indices, e.g. [[0, 1], [1, 2]]"
            if not isinstance(value, list):
                raise ParameterTypeError(key, f"arms must be {form}, got {got}")
            for j, pair in enumerate(value):
                ok = isinstance(pair, list) and len(pair) == 2
                if not ok or not all(isinstance(x, int) and not isinstance(x, bool) for x in pair):
                    raise ParameterTypeError(
                        key,
                        f"arms must be {form} (integers); arms[{j}] is "
                        f"{describe_config_value(pair) if not isinstance(pair, list) else pair}",
                    )
            return tuple((p, c) for p, c in value)
        if key == "clockwise":
            if not isinstance(value, list) or not all(
                isinstance(x, int) and not isinstance(x, bool) for x in value
            ):
                raise ParameterTypeError(
                    key,
                    "clockwise must be an array of arm numbers (integers, 1-based in the order "
                    f"of arms), got {got}",
                )
            return tuple(value)
        if key == "driven":
            form = 'an array of strings "length J" or "angle J", J an arm number'
            if not isinstance(value, list):
                raise ParameterTypeError(key, f"driven must be {form}, got {got}")
            for i, entry in enumerate(value):
                if not isinstance(entry, str):
                    raise ParameterTypeError(
                        key, f"driven must be {form}; driven[{i}] is {describe_config_value(entry)}"
                    )
            return tuple(value)
        return super().config_value(key, value)

    @classmethod
    def from_config(cls, values: Mapping[str, Any]) -> TreeRobot:
        """The tree a ``[robot]`` table describes (keys of :meth:`config_defaults`; empty
        ``rest_lengths`` or ``rest_angles`` stand for their defaults, all 1 and all 0)."""
        args = cls.config_defaults() | dict(values)
        floats: dict[str, Any] = {"radii": np.array(args["radii"], dtype=float)}
        for name in ("rest_lengths", "rest_angles"):
            given = args[name]
            floats[name] = np.array(given, dtype=float) if len(given) else None
        return cls(
            arms=tuple(tuple(pair) for pair in args["arms"]),
            driven=tuple(args["driven"]),
            clockwise=tuple(args["clockwise"]),
            delta=args["delta"],
            **floats,
        )

    def to_config(self) -> dict[str, Any]:
        """The ``[robot]`` table: ``kind``, then the keys of :meth:`config_defaults` (driven
        coordinates as ``"length J"``, ``"angle J"``)."""
        return {
            "kind": self.kind,
            "delta": float(self.delta),
            "radii": np.asarray(self.radii).tolist(),
            "arms": [list(pair) for pair in self.arms],
            "rest_lengths": np.asarray(self.rest_lengths).tolist(),
            "rest_angles": np.asarray(self.rest_angles).tolist(),
            "clockwise": list(self.clockwise),
            "driven": [f"{kind} {arm}" for kind, arm in self.driven],
        }

    def describe(self, symbols: Mapping[str, str]) -> str:
        """``tree robot, arms 0-1, 0-2 (cw), ...; radii ...; rest lengths ...; rest angles
        ...; driving l1, phi3; delta = ...`` (radii and rest lengths normalised to mean 1; the
        rest lengths only where they are not all 1; ``(cw)`` marks a clockwise angle). The
        parts are separated by ``"; "``, where a figure's title may break the line."""

        def numbers(x: jax.Array) -> str:
            return ", ".join(f"{v:.4g}" for v in np.asarray(x))

        arms = ", ".join(
            f"{p}-{c}" + (" (cw)" if j + 1 in self.clockwise else "")
            for j, (p, c) in enumerate(self.arms)
        )
        parts = [f"tree robot, arms {arms}", f"radii {numbers(self.radii)}"]
        if not np.all(np.asarray(self.rest_lengths) == 1.0):
            parts.append(f"rest lengths {numbers(self.rest_lengths)}")
        parts += [
            f"rest angles {numbers(self.rest_angles)}",
            f"driving {', '.join(self.shape_names)}",
            f"{symbols['delta']} = {float(self.delta):.4g}",
        ]
        return "; ".join(parts)
