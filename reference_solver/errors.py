"""The one exception type of the reference solver.

``SolverError`` is raised for a bad scene or parameter (before anything is written) and for a
numerical failure during a run (a NaN, a velocity or number-density blow-up, a particle through
a wall), after every snapshot written so far has been kept. Its message is one sentence naming
the scene, the time, the cause and the fix. It derives from nothing in ``mpsshear`` (the solver
is a producer like any other); ``mpsshear``'s command line maps it to exit status 2.
"""


class SolverError(Exception):
    """The reference solver cannot start or had to stop (bad parameter, NaN, blow-up)."""
