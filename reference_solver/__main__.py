"""``python -m reference_solver SCENE [...]``: the same parser as ``mpsshear run``."""

import sys

try:
    from .cli import run

    code = run()
except KeyboardInterrupt:  # SIGINT while the solver's modules are imported: quiet, as during the run
    print("reference_solver: interrupted", file=sys.stderr)
    code = 130
sys.exit(code)
