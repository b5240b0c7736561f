"""Stage 7, analysis of a compiled model: modes, frequency responses and their input/output
ports, the linear system (:class:`LinearSystem`, a MIMO state space of those ports), dynamic
flexibility, model reduction, ISO 2631 weighting, model updating, and the verification ladder
(``kanegen check``). Frequencies in Hz unless a name says rad/s.
"""
from .modes import (  # noqa: F401
    CLASSES,
    RIGID_TOL,
    Modes,
    modes,
    plot_mode_shapes,
    stability,
)
from .ports import (  # noqa: F401
    AXIS,
    Channel,
    ground_direction,
    point_jacobian,
    resolve_input,
    resolve_output,
)
from .response import (  # noqa: F401
    FrequencyResponse,
    ResponseWarning,
    frf,
    plot_frf,
    receptance_vector,
    response_warnings,
    spectrum,
    spectrum_peaks,
    time_response,
)
from .system import LinearSystem, linear_system  # noqa: F401
