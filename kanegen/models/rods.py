"""Chains of rotating elastic rods (seed 001, Zolkiewski): builders and bundled examples.

``rod_chain(n, ...)`` returns a :class:`kanegen.Model` of n uniform rods in the x-y plane: rod 1
turns about the ground origin at omega1 (rad/s), rod k about the deformed tip of rod k-1 at
omega_k relative to it, with a harmonic axial force F at the free end of the last rod (the
seed's unit force for the dynamic flexibility). The seed prints no figure parameters; the
defaults describe polymer rods (E = 3 GPa, rho = 1200 kg/m^3, A = 1 cm^2), soft enough that
a spin rate of ~150 rad/s moves the frequencies visibly while the hoop-free axial stress stays
at a few MPa.
"""
from __future__ import annotations

from ..model.builder import Model

DEFAULT_LENGTHS = (1.0, 0.8, 0.6, 0.5, 0.4)


def rod_chain(n: int, modes: int = 6, fields: str = "in_plane", shape: str = "seed",
              name: str | None = None, omega1: float = 150.0, lengths=None,
              damping: float = 20.0, spin_up: float | None = None,
              effects=("large_motion", "centrifugal", "coriolis", "viscous_damping")) -> Model:
    """n rods (1..5 with the default lengths), ``modes`` assumed modes per field and rod.

    Parameters (defaults, SI): Ey (N/m^2), rho (kg/m^3), A (m^2), l<k> (m), omega<k> (rad/s;
    omega1 = ``omega1``, the others 0 so the small-oscillation equations are time-invariant),
    beta (1/s) the external damping, F_amp (N) and f_load (Hz) of the tip force. With
    ``spin_up`` (s) rod 1 spins up smoothly from rest to omega1 over that time instead.
    """
    lengths = tuple(lengths or DEFAULT_LENGTHS[:n])
    if not 1 <= n <= len(lengths):
        raise ValueError(f"give {n} lengths (defaults exist for 1..{len(DEFAULT_LENGTHS)} rods)")
    params = {"Ey": {"value": 3.0e9, "unit": "N/m^2"},
              "rho": {"value": 1200.0, "unit": "kg/m^3"},
              "A": {"value": 1.0e-4, "unit": "m^2"},
              "beta": {"value": float(damping), "unit": "1/s"},
              "F_amp": {"value": 1.0, "unit": "N"},
              "f_load": {"value": 100.0, "unit": "Hz"}}
    for k in range(1, n + 1):
        params[f"l{k}"] = {"value": float(lengths[k - 1]), "unit": "m"}
        params[f"omega{k}"] = {"value": float(omega1) if k == 1 else 0.0, "unit": "rad/s"}
    if spin_up is not None:
        params["t_spin"] = {"value": float(spin_up), "unit": "s"}
    m = Model(name or f"rod_chain{n}", parameters=params, effects=list(effects),
              description=f"{n} elastic rods in a plane, rod 1 turning about the origin, each next "
                          "rod about the previous rod's tip (seed 001); axial harmonic force at "
                          "the free end of the last rod.")
    for k in range(1, n + 1):
        if k == 1 and spin_up is not None:
            rotation = {"type": "spin_up", "rate": "omega1", "duration": "t_spin"}
        else:
            rotation = {"type": "constant_rate", "rate": f"omega{k}"}
        m.add_rod(f"rod{k}", parent="ground" if k == 1 else f"rod{k - 1}", length=f"l{k}",
                  density="rho", area="A", young="Ey", damping="beta", modes=modes,
                  fields=fields, shape=shape, rotation=rotation)
    m.add_load("F", f"rod{n}", {"type": "harmonic", "amplitude": "F_amp", "frequency": "f_load"},
               point=(f"l{n}", 0, 0), direction="x", frame="body")
    return m
