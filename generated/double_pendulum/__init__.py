"""double_pendulum: compiled kanegen model -- generated, do not edit.

    from kanegen.generated.double_pendulum import model
    model.coordinates, model.parameters, model.mass_matrix(q), model.rhs

Its description, parameter defaults and provenance are in metadata.json beside this file.
"""
# 2 bodies, 2 coordinates, effects: large_motion, gravity
from kanegen.loader import bundled_model as _bundled_model

model = _bundled_model(__name__)
