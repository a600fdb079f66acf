"""Gradient-based optimisation of a :class:`~vswim.objectives.Problem` from many starts at once:
the optimisers and their drivers.

Contract. :mod:`vswim.optimise.step` holds the optimiser once: its settings
(:class:`Optimiser`), the compiled update (one optax update, Adam or L-BFGS with a zoom line
search, and the verdict on the new iterate), the stopping and restart rules, the feasibility
test and the failure codes (:class:`Failure`). Two drivers run it:

* :func:`optimise` (:mod:`vswim.optimise.host`), a Python loop on the host with a progress
  callback, a callback after every step (checkpoints, :class:`LoopState`), resumption bit for
  bit, and the whole history; ``vswim run`` uses it;
* :func:`optimise_batch` (:mod:`vswim.optimise.batch`), a ``lax.while_loop`` per start that can
  be vmapped and jitted with its caller; ``vswim sweep`` optimises every point with it.

For the same problem and starts they reach the same optimum, with the same convergence flags,
failures and step counts.

A third optimiser, ``"lbfgsb"`` (:mod:`vswim.optimise.lbfgsb`), is SciPy's L-BFGS-B driven
from the host around one compiled value-and-gradient of the scaled loss: :func:`optimise` runs
it (with the same result, progress and stopping rules, but no ``resume``), the batch driver
does not (:data:`COMPILED` lists the optimisers both drivers run, :data:`HOST_DRIVEN` the
others).

:func:`optimise` compiles its two programs (the start, which also evaluates the final
parameters, and the step) in two background threads as soon as it is called
(:func:`precompile`, :func:`compile_soon`), each waited for before its first call: on two
cores the start compiles while the step does.
"""

from vswim.optimise.batch import BatchResult as BatchResult
from vswim.optimise.batch import descend as descend
from vswim.optimise.batch import optimise_batch as optimise_batch
from vswim.optimise.host import LoopState as LoopState
from vswim.optimise.host import OptimisationError as OptimisationError
from vswim.optimise.host import OptimisationResult as OptimisationResult
from vswim.optimise.host import StepReport as StepReport
from vswim.optimise.host import compile_soon as compile_soon
from vswim.optimise.host import optimise as optimise
from vswim.optimise.host import precompile as precompile
from vswim.optimise.host import ready as ready
from vswim.optimise.host import state_template as state_template
from vswim.optimise.step import COMPILED as COMPILED
from vswim.optimise.step import FAILURES as FAILURES
from vswim.optimise.step import HOST_DRIVEN as HOST_DRIVEN
from vswim.optimise.step import OPTIMISERS as OPTIMISERS
from vswim.optimise.step import Failure as Failure
from vswim.optimise.step import Optimiser as Optimiser
from vswim.optimise.step import _start as _start
from vswim.optimise.step import _step as _step
from vswim.optimise.step import feasible as feasible
from vswim.optimise.step import verdict as verdict

__all__ = [
    "COMPILED",
    "FAILURES",
    "HOST_DRIVEN",
    "OPTIMISERS",
    "BatchResult",
    "Failure",
    "LoopState",
    "OptimisationError",
    "OptimisationResult",
    "Optimiser",
    "StepReport",
    "compile_soon",
    "descend",
    "feasible",
    "optimise",
    "optimise_batch",
    "precompile",
    "ready",
    "state_template",
    "verdict",
]
