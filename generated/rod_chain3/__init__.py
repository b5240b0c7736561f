"""rod_chain3: compiled kanegen model -- generated, do not edit.

3 elastic rods in a plane, rod 1 turning about the origin, each next rod about the previous rod's tip (seed 001); axial harmonic force at the free end of the last rod.

    from kanegen.generated.rod_chain3 import model
    model.coordinates, model.parameters, model.mass_matrix(q), model.rhs
"""
# source: rod_chain3.toml  sha256 5bf2ac087a1c14959e11e10e00aa30469bcd4db711214e278fe0a8b5d3a30ddf
# kanegen 0.1.0, SymPy 1.14.0, Cython 3.3.2
# 3 bodies, 36 coordinates, 12 parameters, effects: large_motion, centrifugal, coriolis, viscous_damping
from kanegen.runtime import CompiledModel as _CompiledModel

from . import _kernels

model = _CompiledModel(_kernels)
