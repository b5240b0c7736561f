"""The seated human of seed 002 on a vibrating seat: a nonlinear spine spring the model lacks.

The trunk of the 13-segment human (pelvis, lumbar, chest, neck, head on vertical joint springs
and dampers, Table 3 masses, Table 5 k and c) sits on a seat whose vertical acceleration sweeps
2 -> 9 Hz while it grows from 1 to 6 m/s^2. Accelerometers on the pelvis, lumbar segment, chest
and head are "measured" (6 s at 200 Hz, 0.5 % noise) on a truth whose lumbar spring stiffens
with deflection (cubic, 2e9 N/m^3); the seat acceleration is measured too and drives the model.
diagnose, told that the lumbar and thoracic stiffnesses are uncertain, finds the cubic spring,
locates it at the lumbar joint and fits it; a stiffer linear spring (the refit) is not enough.

    python3 examples/diagnose_spine.py        # about a minute and a half; writes out/
"""
import shutil
from pathlib import Path

import numpy as np

import kanegen
from kanegen.measure import synthetic_measurement
from kanegen.measure.diagnose import apply_candidate, write_report
from kanegen.models.human import ACCELEROMETERS, seat_sweep, stiff_lumbar, trunk_accelerometers

K3_LUMBAR = 2.0e9   # N/m^3


def main():
    out = Path("out/diagnose_spine")
    out.mkdir(parents=True, exist_ok=True)
    trunk = trunk_accelerometers()
    model_file = out / "trunk.toml"
    model_file.write_text(trunk)
    (out / "truth.toml").write_text(stiff_lumbar(trunk.replace('name = "human13_trunk_chain"',
                                                               'name = "trunk_truth"'), K3_LUMBAR))
    truth = kanegen.load(out / "truth.toml")
    t = np.arange(0, 6, 1 / 200)
    seat = seat_sweep(t)
    data = out / "spine.csv"
    synthetic_measurement(truth, t, list(ACCELEROMETERS), {"ground_acceleration": seat},
                          noise=0.005, seed=5, path=data)
    print(kanegen.compare(model_file, data).summary())
    d = kanegen.diagnose(model_file, data, uncertain=["k_lumbar_z", "k_thoracic_z"],
                         pairs=False)
    print(d.summary())
    fixed = out / "trunk_spine.toml"
    if fixed.exists():
        fixed.unlink()
    apply_candidate(d, fixed)
    report = write_report(d, out / "report", fixed_model_file=fixed)
    print(f"wrote {fixed} and {report}")
    docs = Path(__file__).resolve().parent.parent / "docs"
    shutil.copy(out / "report" / "overlay.png", docs / "diagnose_spine.png")


if __name__ == "__main__":
    main()
