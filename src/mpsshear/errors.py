"""Exception types. Every error a user can cause is an :class:`MpsshearError`.

The command line prints ``str(error)`` as one line and exits with status 2, so messages must
name the file, the field and the fix in one sentence.
"""


class MpsshearError(Exception):
    """Base class for errors caused by input, configuration or numerical trouble."""


class InputError(MpsshearError):
    """A file or folder cannot be read as particle snapshots (missing, damaged, ambiguous)."""


class CaseError(MpsshearError):
    """Case metadata is missing, malformed or inconsistent with the data."""


class EstimatorError(MpsshearError):
    """A wall-shear estimate cannot be made from the data given (no walls, no fluid...)."""


class SolverError(MpsshearError):
    """The reference solver stopped: a NaN, a blow-up or a bad parameter."""


class CaseWarning(UserWarning):
    """A warning about the case metadata itself (an unknown key, a foreign case.json), given when the
    case is first loaded. Commands load the same case again (merged with flags, per snapshot) and
    silence this category there, so that the user reads it once, not once per snapshot."""
