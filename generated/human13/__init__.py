"""human13: compiled kanegen model -- generated, do not edit.

13-segment, 78-DOF seated human (Amirouche 1987) under vertical seat vibration.

    from kanegen.generated.human13 import model
    model.coordinates, model.parameters, model.mass_matrix(q), model.rhs
"""
# source: human13.toml  sha256 123749e760269884bd37e3fcd9e944d1718e023e1f668f78aa0c2630aad4a6a2
# kanegen 0.1.0, SymPy 1.14.0, Cython 3.3.2
# 13 bodies, 78 coordinates, 60 parameters, effects: large_motion, gravity, viscous_damping
from kanegen.runtime import CompiledModel as _CompiledModel

from . import _kernels

model = _CompiledModel(_kernels)
