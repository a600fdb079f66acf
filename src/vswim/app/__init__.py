"""The application layer on top of the model: what the ``vswim`` command line is made of.

``vswim.app.config``
    strict TOML config files: reading, sections, validation, building the physics objects.
``vswim.app.run``
    a whole run as one library call: :func:`~vswim.app.run.run` (optimise, re-simulate,
    write) and :func:`~vswim.app.run.evaluate` (simulate the configured stroke, write).
``vswim.app.sweep``
    parameter sweeps: many points evaluated or optimised at once, in sharded chunks.
``vswim.app.results``
    the entries of result.json and result.npz.
``vswim.app.resolution``
    how well the period means are resolved: the result simulated again at four times the
    samples (result.json's and sweep.json's ``resolution_error``).
``vswim.app.checkpoint``
    the optimiser's state on disk, for resuming a run bit for bit.
``vswim.app.plots``
    the PNG figures (matplotlib is imported only to draw them; ``vswim.app.figure_files``
    names them).
``vswim.app.io``
    atomic writes and deterministic ``.npz`` archives, used by every file written.
``vswim.app.cli``
    the ``vswim`` command: argument parsing and printing only.
"""
