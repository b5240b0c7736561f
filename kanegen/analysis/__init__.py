"""Stage 6, analysis of a compiled model: modes, frequency responses and their input/output
ports, dynamic flexibility, model reduction, ISO 2631 weighting, model updating, and the
verification ladder (``kanegen check``). Frequencies in Hz unless a name says rad/s.
"""
from .modes import (  # noqa: F401
    Modes,
    modes,
    plot_mode_shapes,
)
from .ports import (  # noqa: F401
    AXIS,
    point_jacobian,
    Channel,
    resolve_input,
    resolve_output,
    ground_direction,
)
from .response import (  # noqa: F401
    FrequencyResponse,
    frf,
    receptance_vector,
    time_response,
    spectrum,
    spectrum_peaks,
    plot_frf,
)
