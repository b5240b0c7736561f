"""chain4: compiled kanegen model -- generated, do not edit.

4-link 3D pendulum chain of uniform rods on spherical joints.

    from kanegen.generated.chain4 import model
    model.coordinates, model.parameters, model.mass_matrix(q), model.rhs
"""
# source: chain4.toml  sha256 25139bd3a7839c7983e513a92197fe4bc8183e8c7c496ce8b024a6285ce520af
# kanegen 0.1.0, SymPy 1.14.0, Cython 3.3.2
# 4 bodies, 12 coordinates, 3 parameters, effects: large_motion, gravity
from kanegen.runtime import CompiledModel as _CompiledModel

from . import _kernels

model = _CompiledModel(_kernels)
