"""double_pendulum: compiled kanegen model -- generated, do not edit.

Planar double pendulum of two uniform slender rods swinging about parallel y axes.

    from kanegen.generated.double_pendulum import model
    model.coordinates, model.parameters, model.mass_matrix(q), model.rhs
"""
# source: double_pendulum.toml  sha256 8453c6a346f7f5e971a90ff849334e1e959d58b80374c71cd162ceb36c2eb00e
# kanegen 0.1.0, SymPy 1.14.0, Cython 3.3.2
# 2 bodies, 2 coordinates, 5 parameters, effects: large_motion, gravity
from kanegen.runtime import CompiledModel as _CompiledModel

from . import _kernels

model = _CompiledModel(_kernels)
