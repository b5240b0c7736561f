"""pendulum: compiled kanegen model -- generated, do not edit.

Simple pendulum: point-like bob on a massless rod, swinging about y.

    from kanegen.generated.pendulum import model
    model.coordinates, model.parameters, model.mass_matrix(q), model.rhs
"""
# source: pendulum.toml  sha256 72ea85ce4895c3f2f83865849cbc857dc21addc257bf24544d3bdeac8fe68299
# kanegen 0.1.0, SymPy 1.14.0, Cython 3.3.2
# 1 bodies, 1 coordinates, 3 parameters, effects: large_motion, gravity
from kanegen.runtime import CompiledModel as _CompiledModel

from . import _kernels

model = _CompiledModel(_kernels)
