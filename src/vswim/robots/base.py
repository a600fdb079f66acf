"""What a robot is: spheres in a plane whose body-frame positions are functions of a shape.

A robot is a small immutable pytree of float parameters (:func:`vswim._pytree.pytree_dataclass`)
implementing :class:`Robot`. It knows

* its dimensionless drag radii ``R_nu`` (Stokes drag ``6 pi eta R_char R_nu``, so the
  single-sphere friction is ``-R_nu v`` in the units of docs/model.md §1);
* its physical radii ``a_nu = (2 delta / 3) R_nu`` in units of the mean arm length ``L``;
* its reference shape ``q0`` and the body-frame positions ``b_nu(q)`` of the sphere centres for
  a shape ``q``, with sphere 0 at the body origin and the body axis along ``x``;
* its arms, and how it reads itself from a config's ``[robot]`` table and writes itself back;
* optionally a fast solve of its force balance (a symmetry the general solve does not use),
  its leading-order drift and small-amplitude optima, and a feasibility margin of its angles.

Nothing outside a robot's own module asks which robot it holds: a new robot is one module with
a subclass of :class:`Robot` decorated with :func:`register` (and imported by
:mod:`vswim.robots`). Units: lengths in ``L``; ``delta = 3 R_char / (2 L)``.
"""

from __future__ import annotations

import abc
import dataclasses
import math
from collections.abc import Mapping
from typing import TYPE_CHECKING, Any, ClassVar, TypeVar, cast

import jax
import jax.numpy as jnp
import numpy as np

from vswim._checks import ParameterError, ParameterTypeError
from vswim._compile import jit
from vswim._registry import Registry

if TYPE_CHECKING:
    from vswim.balance import Instant
    from vswim.hydro import Model
    from vswim.objectives import Problem
    from vswim.stroke import FourierStroke

__all__ = [
    "Robot",
    "describe_config_value",
    "get",
    "kinds",
    "physical_radii",
    "reference_shape",
    "register",
    "sphere_radii",
]


class Robot(abc.ABC):
    """A planar robot of spheres and arms (see the module docstring).

    Class attributes:
        kind: the name of the robot in a config's ``[robot] kind``.
        title: how the robot is called in text (``"V-robot"``).
        shape_names: ASCII names of the shape coordinates ``q`` (``("l", "phi")``); the rows
            of a :class:`~vswim.FourierStroke` for this robot, in this order.
        shape_labels: the same in matplotlib mathtext, for figures.
        shape_units: the unit of each shape coordinate, in mathtext (``$L$``, ``rad``).
        arm_pairs: the spheres each arm joins.
        sphere_roles: names of particular spheres (``{0: "apex"}``), for figures.
        geometry: the parameters that may be optimised with the stroke, each with the scale of
            its box (``"linear"`` or ``"log"``).
        parameter_ndim: the number of dimensions of each parameter that is not a scalar
            (``{"radii": 1}``); a robot with more is a batch, to be vmapped over.

    A robot whose number of shape coordinates depends on its parameters (the linear chain)
    overrides ``shape_names``, ``shape_labels``, ``shape_units`` and ``arm_pairs`` with
    properties, so read them through the instance (``robot.shape_names``), not the class.
    """

    kind: ClassVar[str]
    title: ClassVar[str]
    shape_names: ClassVar[tuple[str, ...]]
    shape_labels: ClassVar[tuple[str, ...]]
    shape_units: ClassVar[tuple[str, ...]]
    arm_pairs: ClassVar[tuple[tuple[int, int], ...]]
    sphere_roles: ClassVar[Mapping[int, str]] = {}
    geometry: ClassVar[Mapping[str, str]] = {}
    parameter_ndim: ClassVar[Mapping[str, int]] = {}

    delta: jax.Array

    # ---- geometry -------------------------------------------------------------------------

    @abc.abstractmethod
    def drag_radii(self) -> jax.Array:
        """Dimensionless drag radii ``R_nu``, shape ``(n,)``, of mean 1 (summing to ``n``)."""

    @abc.abstractmethod
    def reference_shape(self) -> jax.Array:
        """Mean shape ``q0``, shape ``(m,)``, about which the stroke oscillates."""

    @abc.abstractmethod
    def body_positions(self, q: jax.Array) -> jax.Array:
        """Sphere centres in the body frame for shape ``q`` (shape ``(m,)``), shape ``(n, 2)``."""

    @abc.abstractmethod
    def arm_lengths(self, q: jax.Array) -> jax.Array:
        """Lengths of the arms for shape ``q``; each must stay positive."""

    def reference_label(self) -> str:
        """The mean shape ``q0`` in mathtext, for figures (its values; a robot may name them)."""
        values = ", ".join(f"{float(x):.3g}" for x in np.asarray(self.reference_shape()))
        return f"$({values})$"

    def physical_radii(self) -> jax.Array:
        """Sphere radii ``a_nu = (2 delta / 3) R_nu`` in units of ``L``, shape ``(n,)``."""
        return _physical(self.delta, self.drag_radii())

    def angle_margin(self, q: jax.Array) -> jax.Array:
        """The smallest distance of a joint angle from the ends of its range over the shapes
        ``q`` (shape ``(N, m)``); positive where every angle is admissible. ``pi / 2`` for a
        robot without angles."""
        del q
        return jnp.asarray(0.5 * jnp.pi)

    # ---- dynamics -------------------------------------------------------------------------

    def instantaneous(self, q: jax.Array, q_rate: jax.Array, model: Model) -> Instant | None:
        """A faster solve of the force- and torque-free motion at shape ``q``, rate
        ``q_rate`` (see :func:`vswim.dynamics.instantaneous`), or ``None`` to use the general
        ``2n x 2n`` solve. It must give the same numbers as the general solve. Asked only under
        a model built pair by pair (:attr:`vswim.hydro.Model.pairwise`: unbounded fluid), so it
        may use :meth:`~vswim.hydro.Model.self_coefficient` and
        :meth:`~vswim.hydro.Model.pair_coefficients`; near a wall the general solve is taken."""
        del q, q_rate, model
        return None

    def asymptotic_drift(
        self, eps: jax.Array, stroke: FourierStroke, model: Model
    ) -> jax.Array | None:
        """The drift at leading order in ``eps`` and ``delta`` (units ``L omega``), where a
        closed form is known; ``None`` otherwise."""
        del eps, stroke, model
        return None

    def asymptotic_drift_formula(self, model: Model) -> str:
        """The formula :meth:`asymptotic_drift` evaluates, in one line of ASCII."""
        del model
        return ""

    def phase_optimum(
        self, objective: str, eps: jax.Array, model: Model
    ) -> tuple[jax.Array, jax.Array] | None:
        """``(value, theta)``: the small-amplitude optimum of the paper's phase problem (the
        harmonic stroke ``q~_1 = cos(tau)``, ``q~_2 = cos(tau - theta)`` with ``theta`` free)
        for ``objective`` (``"drift"`` or ``"efficiency"``), traceable in every parameter;
        ``None`` where no closed form is known."""
        del objective, eps, model
        return None

    def small_amplitude_optimum(self, problem: Problem) -> dict[str, Any] | None:
        """The small-amplitude optimum of ``problem`` at this robot's geometry (see
        :func:`vswim.objectives.asymptotic_reference`), ``None`` where none is known. By
        default the certificate of :func:`vswim.small_amplitude.problem_optimum`, from the
        curvature of the robot's connection and its power metric; a robot with closed forms
        may return those instead."""
        from vswim.small_amplitude import problem_optimum

        return problem_optimum(problem, self)

    # ---- parameters and configs -----------------------------------------------------------

    def with_geometry(self, **values: jax.Array) -> Robot:
        """This robot with some of its :attr:`geometry` parameters replaced (traceable)."""
        for name in values:
            if name not in self.geometry:
                raise ParameterError(
                    "geometry",
                    f"the {self.title} has no geometry parameter {name!r}"
                    + (f" (it has {', '.join(self.geometry)})" if self.geometry else ""),
                )
        return self.replace(**values)

    def parameters(self) -> dict[str, Any]:
        """The robot's float parameters (its pytree leaves), by name; not its
        :meth:`structure`."""
        return {
            f.name: getattr(self, f.name)
            for f in dataclasses.fields(cast(Any, self))
            if not f.metadata.get("static", False)
        }

    def structure(self) -> dict[str, Any]:
        """The robot's static fields (declared with :func:`vswim._pytree.static_field`: which
        spheres the arms join, which coordinates the stroke drives, ...), by name: part of the
        pytree's structure, so the same for every robot of a batch; empty for most robots."""
        return {
            f.name: getattr(self, f.name)
            for f in dataclasses.fields(cast(Any, self))
            if f.metadata.get("static", False)
        }

    def replace(self, **values: Any) -> Robot:
        """This robot with some of its parameters replaced (through the constructor, so
        concrete values are checked; traced values pass through)."""
        return type(self)(**(self.structure() | self.parameters() | values))

    @classmethod
    @abc.abstractmethod
    def config_defaults(cls) -> dict[str, Any]:
        """The keys of this robot's ``[robot]`` table (besides ``kind``) with their defaults,
        in the order :meth:`to_config` writes them. A float default takes a number, a tuple
        default an array of numbers (see :meth:`config_value`)."""

    @classmethod
    def config_value(cls, key: str, value: Any) -> Any:
        """The value of ``key`` in a config's ``[robot]`` table, as TOML reads it (a number, a
        string, an array, a table), checked for its type and returned in the form of its
        default in :meth:`config_defaults` (a float, or a tuple for an array), which
        :meth:`from_config` takes. Ranges and the consistency of several keys are left to the
        constructor.

        Here a key whose default is a float takes a finite number (an integer is converted, a
        boolean refused), any other key a flat array of finite numbers. A robot with keys of
        other types (integers, strings, nested arrays) overrides this for those keys.

        Raises:
            ParameterTypeError, ParameterError: (parameter ``key``) with a message
                ``"<key> must ..."`` saying what is allowed.
        """
        if isinstance(cls.config_defaults()[key], float):
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise ParameterTypeError(
                    key, f"{key} must be a number, got {describe_config_value(value)}"
                )
            if not math.isfinite(value):
                raise ParameterError(key, f"{key} must be a finite number")
            return float(value)
        if not isinstance(value, list):
            raise ParameterTypeError(
                key, f"{key} must be an array of numbers, got {describe_config_value(value)}"
            )
        for item in value:
            if isinstance(item, bool) or not isinstance(item, (int, float)):
                raise ParameterTypeError(
                    key, f"{key} must be an array of numbers, found {describe_config_value(item)}"
                )
            if not math.isfinite(item):
                raise ParameterError(key, f"{key} must contain only finite numbers")
        return tuple(float(v) for v in value)

    @classmethod
    def from_config(cls, values: Mapping[str, Any]) -> Robot:
        """The robot a ``[robot]`` table describes (keys of :meth:`config_defaults`; missing
        keys take their defaults). Ranges are checked by the constructor, whose errors name
        the parameter (:class:`vswim._checks.ParameterError`)."""
        args = cls.config_defaults() | dict(values)
        return cls(**{k: (np.array(v, dtype=float) if isinstance(v, (tuple, list)) else v)
                      for k, v in args.items()})  # fmt: skip

    def to_config(self) -> dict[str, Any]:
        """The ``[robot]`` table of this robot, ``kind`` first, values as plain floats."""
        out: dict[str, Any] = {"kind": self.kind}
        for name in self.config_defaults():
            value = np.asarray(getattr(self, name))
            out[name] = value.tolist() if value.ndim else float(value)
        return out

    def concrete(self) -> Robot:
        """This robot with plain float64 values (a decoded optimum, as result.json holds it)."""
        values: dict[str, Any] = {}
        for name, leaf in self.parameters().items():
            value = np.asarray(leaf, dtype=float)
            values[name] = value if value.ndim else float(value)
        return type(self)(**(self.structure() | values))

    @abc.abstractmethod
    def describe(self, symbols: Mapping[str, str]) -> str:
        """One line naming the robot and its parameters, with the symbols in ``symbols``
        (``"Phi"``, ``"rho"``, ``"delta"``, ... to ASCII or mathtext)."""


def describe_config_value(value: Any) -> str:
    """What kind of TOML value ``value`` is, for messages (``"a string"``, ``"an array"``)."""
    if isinstance(value, bool):
        return "a boolean"
    names = ((int, "an integer"), (float, "a float"), (str, "a string"), (list, "an array"),
             (dict, "a table"))  # fmt: skip
    for kind, name in names:
        if isinstance(value, kind):
            return name
    return f"a {type(value).__name__}"


def physical_radii(robot: Robot) -> jax.Array:
    """Sphere radii ``a_nu = (2 delta / 3) R_nu`` in units of ``L``, shape ``(n,)``."""
    return robot.physical_radii()


def _physical(delta: Any, drag: Any) -> Any:
    """``a_nu = (2 delta / 3) R_nu``, of JAX or NumPy arrays."""
    return (2.0 * delta / 3.0) * drag


def _drag(robot: Robot) -> jax.Array:
    return robot.drag_radii()


_drag_program = jit(_drag)


def _reference(robot: Robot) -> jax.Array:
    return robot.reference_shape()


#: ``robot.reference_shape()`` compiled as one program (applied eagerly, each of its
#: operations would compile one); inside a trace it is traced inline.
reference_shape = jit(_reference)


def sphere_radii(robot: Robot) -> tuple[Any, Any]:
    """``(robot.drag_radii(), robot.physical_radii())``. For a concrete robot, NumPy arrays: the
    drag radii from one compiled program (applied eagerly, each of their operations would
    compile one), the physical radii from them by the same IEEE products as
    :meth:`Robot.physical_radii` (the same bits, but where XLA would flush a subnormal
    radius to zero)."""
    drag = _drag_program(robot)
    if isinstance(drag, jax.core.Tracer):  # a traced robot, or a call inside a trace
        return drag, _physical(robot.delta, drag)
    drag = np.asarray(drag)
    return drag, _physical(np.asarray(robot.delta), drag)


R = TypeVar("R", bound=type[Robot])

#: The robot classes by ``[robot] kind``.
ROBOTS_BY_KIND: Registry[type[Robot]] = Registry("kind", "robot kind", lambda cls: cls.kind)


def register(cls: R) -> R:
    """Class decorator: ``[robot] kind = cls.kind`` builds a ``cls``."""
    ROBOTS_BY_KIND.register(cls)
    return cls


def kinds() -> tuple[str, ...]:
    """The registered robot kinds, in the order they were registered."""
    return ROBOTS_BY_KIND.names()


def get(kind: str) -> type[Robot]:
    """The robot class of ``kind``.

    Raises:
        ParameterError: (parameter ``"kind"``) no robot of that kind is registered.
    """
    return ROBOTS_BY_KIND.get(kind)
