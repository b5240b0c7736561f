"""Model against measurement on a rotating rig: which effect is missing, add it, watch the error
fall.

A 2 kg mass on springs (800 N/m) slides in the plane of a table that spins up to 5 rad/s in 2 s.
The "measurement" (6 s at 200 Hz, 0.5 % noise) comes from the full model; the model handed to
diagnose leaves out the centrifugal and Coriolis terms (effects = ["large_motion"]). Neither
term alone closes the gap -- diagnose tries pairs and finds both -- then writes the fixed model
file, rebuilds it, and a before/after report with plots.

    python3 examples/diagnose_turntable.py        # about a minute (four builds), writes out/
"""
import shutil
from pathlib import Path

import numpy as np

import kanegen
from kanegen.measure.diagnose import apply_candidate, write_report
from kanegen.models import turntable


def main():
    out = Path("out/diagnose_turntable")
    out.mkdir(parents=True, exist_ok=True)
    (out / "truth.toml").write_text(turntable(5.0, spin_up=2.0, name="turntable_truth"))
    model_file = out / "turntable.toml"
    model_file.write_text(turntable(5.0, spin_up=2.0, effects=["large_motion"]))
    truth = kanegen.load(out / "truth.toml")
    t = np.arange(0, 6, 1 / 200)
    res = kanegen.simulate(truth, (0, t[-1]), x0={"slider_tx": 0.05}, t_eval=t)
    rng = np.random.default_rng(2)
    cols = [t] + [res[c] + 0.005 * np.std(res[c]) * rng.normal(size=len(t))
                  for c in ("slider_tx", "slider_ty")]
    data = out / "spin.csv"
    np.savetxt(data, np.column_stack(cols), delimiter=",", header="t,slider_tx,slider_ty",
               comments="")
    print(kanegen.compare(model_file, data).summary())
    d = kanegen.diagnose(model_file, data)
    print(d.summary())
    fixed = out / "turntable_fixed.toml"
    if fixed.exists():
        fixed.unlink()
    apply_candidate(d, fixed)
    report = write_report(d, out / "report", fixed_model_file=fixed)
    print(f"wrote {fixed} and {report}")
    docs = Path(__file__).resolve().parent.parent / "docs"
    shutil.copy(out / "report" / "overlay.png", docs / "diagnose_overlay.png")
    shutil.copy(out / "report" / "errors.png", docs / "diagnose_errors.png")


if __name__ == "__main__":
    main()
