"""Stage 1, the model description: what a model file or the Python API holds, read and checked
(:func:`read_model`, :func:`model_from_dict`), built (:class:`Model`), and written back
(:func:`to_toml`). Expressions in it are read by :mod:`kanegen.model.expressions`, which
executes nothing. Units SI: m, kg, kg m^2, s, rad, N, N m.
"""
from .description import (  # noqa: F401
    GROUND,
    AXES,
    EFFECTS,
    JOINT_TYPES,
    Law,
    MAX_TABLE_SAMPLES,
    LAW_KINDS,
    LAW_RANGES,
    Dof,
    Body,
    ROD_SHAPES,
    ROD_FIELDS,
    Rod,
    Load,
    Output,
    GroundMotion,
    ModelDescription,
    default_effects,
    topological_order,
    bodies_parent_first,
)
from .schema import (  # noqa: F401
    REQUIRED,
    Key,
    SECTIONS,
    LAW_DOC,
    section_keys,
    allowed,
    unit,
    reference_markdown,
)
from .reader import (  # noqa: F401
    BODY_KEYS,
    DOF_KEYS,
    ROD_KEYS,
    TOP_KEYS,
    model_from_dict,
    read_model,
)
from .checks import (  # noqa: F401
    validate,
    check_inertia,
)
from .builder import (  # noqa: F401
    Model,
)
from .writer import (  # noqa: F401
    to_toml,
)
