"""Stage 7, the model against measurements: measurement files (:mod:`~kanegen.measure.files`),
the model's channels on a record (:mod:`~kanegen.measure.channels`), where the model fails
(:mod:`~kanegen.measure.compare`), and which effect it lacks (:mod:`kanegen.measure.diagnose`).
"""
from .files import (  # noqa: F401
    MIN_SAMPLES,
    MAX_ANGLE_RAD,
    Measurement,
    measurement_error,
    PROGRESS_BYTES,
    read_measurement,
    is_angle_coordinate,
    channel_names,
    frf_channel,
)
from .channels import (  # noqa: F401
    output_spec,
    simulate_channels,
    stacked_residuals,
    measured_inputs,
    channels_from,
    synthetic_measurement,
    model_frfs,
)
from .compare import (  # noqa: F401
    nrmse,
    Comparison,
    compare,
    DEGREE,
    unit_hints,
)
