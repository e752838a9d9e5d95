"""The one exception family of the toolkit.

Every message names what was wrong, the offending value, and what would fix it, on
one line, so that the CLI can print it as it is (exit 2 for a user's mistake).
"""
from __future__ import annotations


class SynthesisError(Exception):
    """Base class of every error the toolkit raises on purpose."""


class InputError(SynthesisError, ValueError):
    """A user's input (file, argument, value) is malformed or out of range."""


class PoseError(InputError):
    """A pose (4x4 homogeneous matrix) or a poses file is malformed."""


class NoSolutionError(SynthesisError):
    """A computation that must produce a solution produced none."""


class DegeneratePosesError(PoseError):
    """The key poses are valid one by one but admit no isolated solution together
    (two of them are the same pose: a positive-dimensional family of dyads)."""


class NoDyadError(NoSolutionError, PoseError):
    """No dyad of the kind asked for can reach the poses (for instance poses that differ
    only by translations: a 2R dyad turns the paw). A user's input, hence exit 2."""


class SolverError(SynthesisError):
    """The polynomial solver was given a system it cannot handle (not square, not polynomial)."""


class MechanismError(InputError):
    """A mechanism argument is invalid (unknown index, plane that misses an axis, ...)."""


class GearError(SynthesisError):
    """A gear pair cannot be built as asked (no closure, negative radius, ...)."""


class DesignError(InputError):
    """A design file has an unknown key, a wrong type or an impossible value."""


__all__ = [
    "SynthesisError",
    "InputError",
    "PoseError",
    "NoSolutionError",
    "DegeneratePosesError",
    "NoDyadError",
    "SolverError",
    "MechanismError",
    "GearError",
    "DesignError",
]
