"""human13: compiled kanegen model -- generated, do not edit.

13-segment, 78-DOF seated human (Amirouche 1987) under vertical seat vibration.

    from kanegen.generated.human13 import model
    model.coordinates, model.parameters, model.mass_matrix(q), model.rhs
"""
# source: human13.toml  sha256 18f7dea021abc499673d9ba40a6d42efed1a95e27ec589711388d5635aa880ed
# kanegen 0.1.0, SymPy 1.14.0, Cython 3.3.2
# 13 bodies, 78 coordinates, 63 parameters, effects: large_motion, gravity, viscous_damping
from kanegen.runtime import CompiledModel as _CompiledModel

from . import _kernels

model = _CompiledModel(_kernels)
