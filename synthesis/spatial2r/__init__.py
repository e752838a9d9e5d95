"""Spatial 2R synthesis of seed 002: equations (4)-(9), ``synthesize``, the mechanism; the best fit
through more than three poses (``synthesize_approximate``, issue 15)."""
from .equations import GROUPS, LABELS, UNKNOWNS, ConstraintEquations, constraint_equations, displacement_parameters
from .mechanism import Mechanism, random_mechanism, rotation_matrices, screw_transforms
from .synthesize import SynthesisResult, SynthesizedMechanism, synthesize, synthesize_batch, two_r_system
from .approximate import ApproximateResult, FittedMechanism, synthesize_approximate  # n poses (issue 15)

__all__ = [
    "synthesize",
    "synthesize_batch",
    "SynthesisResult",
    "SynthesizedMechanism",
    "Mechanism",
    "random_mechanism",
    "constraint_equations",
    "ConstraintEquations",
    "displacement_parameters",
    "two_r_system",
    "rotation_matrices",
    "screw_transforms",
    "GROUPS",
    "LABELS",
    "UNKNOWNS",
    "synthesize_approximate",
    "ApproximateResult",
    "FittedMechanism",
]
