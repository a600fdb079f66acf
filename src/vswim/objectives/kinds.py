"""Objective kinds: what a run optimises, in which direction, and in which natural unit.

An :class:`Objective` names a period mean of :class:`vswim.SwimResult` (``drift`` ``V`` or
``efficiency`` ``E``), the direction it is optimised in, and the unit that makes it of order
one, ``eps^2 delta^p`` (the paper's natural units: ``V / (eps^2 delta)``,
``E / (eps^2 delta^2)``). The run, the sweep, the printed summary and the figures read their
labels here. A new objective is one :func:`register` call.
"""

from __future__ import annotations

import dataclasses

import jax

from vswim._registry import Registry

__all__ = ["Objective", "get", "names", "register"]


@dataclasses.dataclass(frozen=True)
class Objective:
    """One objective kind.

    Attributes:
        name: its name in ``Problem.objective`` and a config's ``[objective] kind``.
        quantity: the :class:`vswim.SwimResult` field it is made of (``"drift"``, ...).
        sign: ``+1`` to maximise the quantity, ``-1`` to minimise it; the loss minimised is
            ``-sign * quantity / unit``.
        delta_power: ``p`` of the natural unit ``eps^2 delta^p``.
        symbol: the quantity's symbol (``"V"``), and ``mathtext`` the same for figures.
        unit: the natural unit in ASCII (``"eps^2 delta"``).
        description: what is optimised, in a few words.
    """

    name: str
    quantity: str
    sign: float
    delta_power: int
    symbol: str
    mathtext: str
    unit: str
    description: str

    def scale(self, eps: jax.Array, delta: jax.Array) -> jax.Array:
        """The natural unit ``eps^2 delta^p``."""
        unit = eps**2 * delta
        for _ in range(self.delta_power - 1):
            unit = unit * delta
        return unit

    @property
    def label(self) -> str:
        """The scaled quantity in ASCII: ``V / (eps^2 delta)``."""
        return f"{self.symbol} / ({self.unit})"

    @property
    def mathtext_label(self) -> str:
        """The scaled quantity in mathtext: ``$V / (\\varepsilon^2\\delta)$``."""
        unit = r"\varepsilon^2\delta" + ("" if self.delta_power == 1 else f"^{self.delta_power}")
        return f"${self.mathtext} / ({unit})$"

    def from_loss(self, loss: jax.Array) -> jax.Array:
        """The scaled quantity ``quantity / unit`` from the loss ``-sign * quantity / unit``."""
        return -self.sign * loss


#: The objectives by name.
OBJECTIVES_BY_NAME: Registry[Objective] = Registry("objective", "objective", lambda o: o.name)


def register(objective: Objective) -> Objective:
    """Make ``objective`` known by its name."""
    return OBJECTIVES_BY_NAME.register(objective)


def names() -> tuple[str, ...]:
    """The registered objective names, in the order they were registered."""
    return OBJECTIVES_BY_NAME.names()


def get(name: str) -> Objective:
    """The objective called ``name``.

    Raises:
        ParameterError: (parameter ``"objective"``) no objective of that name.
    """
    return OBJECTIVES_BY_NAME.get(name)


DRIFT = register(Objective("drift", "drift", 1.0, 1, "V", "V", "eps^2 delta", "fastest drift"))
REVERSE = register(
    Objective("reverse", "drift", -1.0, 1, "V", "V", "eps^2 delta", "fastest backward drift")
)
EFFICIENCY = register(
    Objective("efficiency", "efficiency", 1.0, 2, "E", "E", "eps^2 delta^2", "Lighthill efficiency")
)
