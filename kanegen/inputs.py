"""Inputs given as samples: :class:`SampledInputs`, measured input channels (a load, the ground
acceleration) on a time grid, linear between samples (s; the channel's SI unit)."""
from __future__ import annotations

import numpy as np


class SampledInputs(dict):
    """Measured inputs as samples on a time grid: a dict of name -> callable of t (linear
    interpolation, what every consumer of an ``inputs`` dict understands) that also keeps the
    samples, so :func:`integrate` can hand them to the C integrator or to the exact linear
    solution without calling back into Python."""

    def __init__(self, t, samples: dict):
        self.t = np.asarray(t, dtype=float)
        self.samples = {k: np.asarray(v, dtype=float) for k, v in samples.items()}
        self._vanish = {}
        super().__init__({k: (lambda tk, v=v: float(np.interp(tk, self.t, v)))
                          for k, v in self.samples.items()})

    def on_grid(self, model, t):
        """(w, flags) on the grid ``t``: w (len(t), padded input count) holds the samples in
        the model's input order, flags marks the sampled channels (None: every input is
        sampled; the others come from the model's laws). None when the samples are not on t."""
        t = np.asarray(t, dtype=float)
        if len(t) != len(self.t) or not np.array_equal(t, self.t):
            return None
        n_alloc = max(len(model.inputs), 1)
        w, flags = np.zeros((len(t), n_alloc)), np.zeros(n_alloc, dtype=np.intc)
        for j, name in enumerate(model.inputs):
            if name in self.samples:
                w[:, j], flags[j] = self.samples[name], 1
        return w, (None if flags[:len(model.inputs)].all() else flags)

    def laws_vanish(self, model, pv, flags):
        """Whether the inputs left to the model's laws are zero on the grid and at the laws'
        breakpoints (a pulse of zero amplitude): then the samples alone drive the model."""
        key = (id(model), np.asarray(pv).tobytes())
        if key not in self._vanish:
            free = [j for j in range(len(model.inputs)) if not flags[j]]
            times = np.concatenate([self.t, model.breakpoints(pv)])
            self._vanish[key] = all(not np.any(model.input_vector(tk, pv)[free])
                                    for tk in times)
        return self._vanish[key]
