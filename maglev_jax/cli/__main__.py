"""``python -m maglev_jax.cli``: the maglev-jax command."""

import sys

from . import main

sys.exit(main())
