"""Stage 1, the model description: what a model file or the Python API holds, read and checked
(:func:`read_model`, :func:`model_from_dict`), built (:class:`Model`), and written back
(:func:`to_toml`). Expressions in it are read by :mod:`kanegen.model.expressions`, which
executes nothing. Units SI: m, kg, kg m^2, s, rad, N, N m.
"""
from .builder import (  # noqa: F401
    Model,
)
from .checks import (  # noqa: F401
    check_inertia,
    validate,
)
from .description import (  # noqa: F401
    AXES,
    EFFECTS,
    FORCE_POSITION,
    FORCE_RATE,
    GROUND,
    JOINT_TYPES,
    LAW_KINDS,
    LAW_RANGES,
    MAX_TABLE_SAMPLES,
    POSITION_LAWS,
    ROD_FIELDS,
    ROD_SHAPES,
    Body,
    Dof,
    GeneralizedForce,
    GroundMotion,
    Law,
    Load,
    ModelDescription,
    Output,
    Rod,
    bodies_parent_first,
    default_effects,
    topological_order,
)
from .reader import (  # noqa: F401
    BODY_KEYS,
    DOF_KEYS,
    TOP_KEYS,
    model_from_dict,
    read_model,
)
from .schema import (  # noqa: F401
    LAW_DOC,
    REQUIRED,
    SECTIONS,
    Key,
    allowed,
    reference_markdown,
    section_keys,
    unit,
)
from .writer import (  # noqa: F401
    ARRAY_TABLES,
    SECTION_TABLES,
    to_toml,
    toml_value,
)
