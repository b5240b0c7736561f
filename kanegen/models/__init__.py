"""Bundled model files (``*.toml`` here) and builders for families of models."""
from __future__ import annotations

from pathlib import Path

from ..model import Model

MODEL_DIR = Path(__file__).resolve().parent


def model_path(name: str) -> Path:
    """Path of a bundled model file by name (e.g. 'double_pendulum')."""
    return MODEL_DIR / f"{name}.toml"


def bundled_model_files() -> list:
    return sorted(MODEL_DIR.glob("*.toml"))


def chain(n: int, name: str | None = None, spherical: bool = True) -> Model:
    """An n-link 3D pendulum chain: uniform rods of length l (m) and mass m (kg) hanging along
    -z, each on a spherical joint (three body-fixed rotations x, y, z; 3n DOF) or, with
    ``spherical=False``, a revolute joint about y (planar, n DOF), under gravity g (m/s^2).
    The same model PyDy's and SymPy's chain benchmarks use."""
    if n < 1:
        raise ValueError("a chain needs at least one link")
    m = Model(name or f"chain{n}", parameters={"m": {"value": 1.0, "unit": "kg"},
                                                "l": {"value": 0.5, "unit": "m"},
                                                "g": {"value": 9.81, "unit": "m/s^2"}},
              gravity=[0, 0, "-g"],
              description=f"{n}-link 3D pendulum chain of uniform rods on "
                          f"{'spherical' if spherical else 'revolute'} joints.")
    for i in range(1, n + 1):
        m.add_body(f"link{i}", parent="ground" if i == 1 else f"link{i - 1}",
                   joint="rotations" if spherical else "revolute",
                   **({"sequence": "xyz"} if spherical else {"axis": "y"}),
                   location=[0, 0, 0 if i == 1 else "-l"], mass="m",
                   mass_centre=[0, 0, "-l/2"], inertia=["m*l**2/12", "m*l**2/12", "m*l**2/200"])
    return m
