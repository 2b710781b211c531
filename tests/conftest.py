import maglev_jax  # noqa: F401  (turns on float64)

import os

# the command line's persistent compilation cache stays off in the tests (hermetic runs);
# tests/io/test_compile_cache.py turns it on where it is the subject
os.environ.setdefault("MAGLEV_JAX_CACHE", "off")
