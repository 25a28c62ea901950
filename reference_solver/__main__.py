"""``python -m reference_solver SCENE [...]``: the same parser as ``mpsshear run``."""

import sys

from .cli import run

sys.exit(run())
