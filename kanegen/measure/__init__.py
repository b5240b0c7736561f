"""Stage 8, the model against measurements: measurement files (:mod:`~kanegen.measure.files`),
the model's channels on a record (:mod:`~kanegen.measure.channels`), where the model fails
(:mod:`~kanegen.measure.compare`), and which effect it lacks (:mod:`kanegen.measure.diagnose`).
"""
from .channels import (  # noqa: F401
    channels_from,
    measured_inputs,
    model_frfs,
    output_spec,
    simulate_channels,
    stacked_residuals,
    synthetic_measurement,
)
from .compare import (  # noqa: F401
    DEGREE,
    Comparison,
    compare,
    nrmse,
    unit_hints,
)
from .files import (  # noqa: F401
    MAX_ANGLE_RAD,
    MIN_SAMPLES,
    PROGRESS_BYTES,
    Measurement,
    channel_names,
    frf_channel,
    is_angle_coordinate,
    measurement_error,
    read_measurement,
)
