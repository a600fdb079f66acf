"""Test configuration: float64 everywhere, broadcasting mistakes fail loudly, and compiled
programs are cached on disk between runs (``VSWIM_JAX_CACHE``; empty disables)."""

import os

import jax

jax.config.update("jax_enable_x64", True)
jax.config.update("jax_numpy_rank_promotion", "raise")

_cache = os.environ.get("VSWIM_JAX_CACHE", os.path.expanduser("~/.cache/vswim/jax"))
if _cache:
    jax.config.update("jax_compilation_cache_dir", _cache)
    jax.config.update("jax_persistent_cache_min_compile_time_secs", 0.5)
