"""Several processes: :mod:`jax.distributed` and the barriers between them.

Contract. :func:`initialise_distributed` starts :mod:`jax.distributed` when asked (arguments or
the ``JAX_*`` environment variables, or a cluster JAX detects) and returns this process's
index and the process count; it must run before JAX creates any array. :func:`barrier` waits
for every process (a no-op for one). The sweep splits its chunks across processes by index
(chunk ``c`` to process ``c % P``) and needs nothing else from here.
"""

from __future__ import annotations

import os

import jax

from vswim.app.config.toml import one_line
from vswim.app.sweep.spec import SweepUsageError

__all__ = ["barrier", "initialise_distributed"]


def initialise_distributed(
    coordinator: str | None = None,
    num_processes: int | None = None,
    process_id: int | None = None,
    auto: bool = False,
) -> tuple[int, int]:
    """Start :mod:`jax.distributed` when asked and return ``(process index, process count)``.

    Asked means: any of ``coordinator``, ``num_processes``, ``process_id`` given, or the
    environment variables ``JAX_COORDINATOR_ADDRESS``, ``JAX_NUM_PROCESSES``,
    ``JAX_PROCESS_ID`` set, or ``auto`` (then JAX detects Slurm, Open MPI and the like). Must
    run before JAX creates any array. Without any of these, one process.

    Raises:
        SweepUsageError: :func:`jax.distributed.initialize` refused (e.g. ``auto`` outside a
            cluster it knows, or an incomplete set of arguments).
    """
    env = os.environ
    coordinator = coordinator or env.get("JAX_COORDINATOR_ADDRESS") or None
    if num_processes is None and env.get("JAX_NUM_PROCESSES"):
        num_processes = int(env["JAX_NUM_PROCESSES"])
    if process_id is None and env.get("JAX_PROCESS_ID"):
        process_id = int(env["JAX_PROCESS_ID"])
    asked = auto or any(v is not None for v in (coordinator, num_processes, process_id))
    if asked and not jax.distributed.is_initialized():
        try:
            jax.distributed.initialize(
                coordinator_address=coordinator, num_processes=num_processes,
                process_id=process_id,
            )  # fmt: skip
        except (ValueError, RuntimeError) as err:
            message = f"jax.distributed.initialize failed: {one_line(str(err))}"
            raise SweepUsageError(message) from err
    return jax.process_index(), jax.process_count()


def barrier(name: str) -> None:
    """Wait for every process to reach the barrier ``name`` (a no-op for one process)."""
    if jax.process_count() > 1:
        from jax.experimental import multihost_utils

        multihost_utils.sync_global_devices(name)
