"""crane_control: robust H∞ and adaptive (MRAC) control of a jib crane with rope hoisting.

A python-control extension reproducing and extending "Adaptive Control for
Jib Crane System with Rope Hoisting and Uncertain Parameters".
"""

from .linear import generalized_plant, servo_matrices, servo_ss, trolley_matrices, trolley_ss
from .parameters import CraneParameters

__version__ = "0.1.0"

__all__ = [
    "CraneParameters",
    "trolley_matrices",
    "servo_matrices",
    "trolley_ss",
    "servo_ss",
    "generalized_plant",
]
