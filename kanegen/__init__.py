"""kanegen: multibody models -> Kane's equations -> generated, compiled C kernels.

Pipeline (one module per stage, data flows one way):
model (description) -> topology (tree arrays) -> kinematics (SymPy mechanics, joint-local)
-> kane (equations in tree form) -> codegen (templates -> generated/) -> build (compile, cache)
-> runtime (compiled model, simulate) -> linear (M0, C, K, modes).
"""
__version__ = "0.1.0"

from .errors import BuildError, InputError, KanegenError, ModelError  # noqa: E402
from .model import Model, read_model  # noqa: E402


def load(name_or_path, **kwargs):
    """A compiled model: bundled name ('double_pendulum'), a model TOML file, or a generated
    folder. Builds (with a cache keyed on the generated code) when needed."""
    from .build import load as _load
    return _load(name_or_path, **kwargs)


def simulate(model, t_span, x0=None, params=None, t_eval=None, inputs=None, **kwargs):
    """Integrate a compiled model; see :func:`kanegen.runtime.simulate`."""
    from .runtime import simulate as _simulate
    return _simulate(model, t_span, x0=x0, params=params, t_eval=t_eval, inputs=inputs, **kwargs)


__all__ = ["Model", "read_model", "load", "simulate", "KanegenError", "ModelError", "BuildError",
           "InputError", "__version__"]
