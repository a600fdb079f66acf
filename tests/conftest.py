"""Test configuration: float64 everywhere, broadcasting mistakes fail loudly, XLA's classic
loop emitters for every program (as the ``vswim`` command chooses: :mod:`vswim._compile`), and
compiled programs cached on disk between runs (``VSWIM_JAX_CACHE``; empty disables)."""

import os

from vswim._compile import prefer_classic_emitters

prefer_classic_emitters(os.environ)  # before JAX starts its backend; inherited by subprocesses

import jax  # noqa: E402
import pytest  # noqa: E402

jax.config.update("jax_enable_x64", True)
jax.config.update("jax_numpy_rank_promotion", "raise")

_cache = os.environ.get("VSWIM_JAX_CACHE", os.path.expanduser("~/.cache/vswim/jax"))
if _cache:
    jax.config.update("jax_compilation_cache_dir", _cache)
    jax.config.update("jax_persistent_cache_min_compile_time_secs", 0.5)


@pytest.fixture(autouse=True, scope="module")
def _release_compiled_programs():
    """Drop the compiled programs of a test module once it is done.

    Every XLA CPU executable holds a few memory mappings for its code, and they are only
    released with the executable. A process running the whole suite accumulated more than the
    kernel's limit ``vm.max_map_count`` (65530 here) and crashed inside XLA when the next
    mapping failed; programs a later module needs again come back from the on-disk cache.
    """
    yield
    jax.clear_caches()
