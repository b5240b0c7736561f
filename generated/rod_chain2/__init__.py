"""rod_chain2: compiled kanegen model -- generated, do not edit.

2 elastic rods in a plane, rod 1 turning about the origin, each next rod about the previous rod's tip (seed 001); axial harmonic force at the free end of the last rod.

    from kanegen.generated.rod_chain2 import model
    model.coordinates, model.parameters, model.mass_matrix(q), model.rhs
"""
# source: rod_chain2.toml  sha256 ed28c9e3d9ce955750eb28a421eb94dca64b32fdea086d85bdfa4345065e9903
# kanegen 0.1.0, SymPy 1.14.0, Cython 3.3.2
# 2 bodies, 24 coordinates, 10 parameters, effects: large_motion, centrifugal, coriolis, viscous_damping
from kanegen.runtime import CompiledModel as _CompiledModel

from . import _kernels

model = _CompiledModel(_kernels)
