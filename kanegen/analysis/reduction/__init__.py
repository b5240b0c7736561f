"""Model reduction of one input/output channel (issue 6): continued fractions with frequency
matching (seed 000, second note), against balanced and modal truncation.

The full model's G(s) = s^order c (M s^2 + C s + K)^-1 b + feed is a :class:`TransferFunction`
built by :func:`transfer_function` with the same input/output resolution as
:func:`kanegen.analysis.frf` (so ``G(j 2 pi f)`` is exactly the FRF): pointwise evaluation,
balanced state space, time moments and Markov parameters, and num/den where the order allows
(exact up to 12 DOF, float with measured accuracy up to 40 states, else refused).

Every method (and :func:`reduce`) takes a :class:`TransferFunction` or a SISO
:class:`~kanegen.analysis.system.LinearSystem` with a second-order form (from
:func:`~kanegen.analysis.system.linear_system` or :meth:`TransferFunction.system`), converted by
:func:`as_transfer_function`, and returns a :class:`ReducedModel` - itself a LinearSystem
named after the full model's input and output.

Reduction methods (all return a :class:`ReducedModel` with the same interface):

``cf``  :func:`reduce_cf` -- the seed's method: Cauer continued fraction about s = 0 for i terms
        (Eq. 3-5), about s = infinity for j terms on the reversed remainder (Eq. 6-8), the
        remainder replaced by T_N/T_D of order m with y_{m-1} = 1 (Eq. 9-10) fitted so that it
        equals the true remainder at s = j w_1..j w_m (Eq. 11), then back-substituted to
        R(s) of order r = (i + j)/2 + m. See its docstring for the reading of the order
        relation and for the two equivalent routes (Routh array on num/den, or the same
        recurrences on the moment/Markov series, which needs no polynomial of G: the 78-DOF
        model is reduced directly, without a pre-reduced intermediate model).
        :func:`reduce_cf_search` chooses i, j and the points (phase crossover kept, peaks,
        band points) as the stable R with the smallest band error - the CF itself does not
        guarantee a stable R, and with the seed's two points it often is not.
``bt``  :func:`balanced_truncation` -- square-root balanced truncation (Lyapunov gramians by
        :func:`scipy.linalg.solve_continuous_lyapunov`, square-root factors, SVD); Hankel
        singular values and the bound ||G - R||_inf <= 2 sum(discarded sigma).
``modal`` :func:`modal_truncation` -- keep the r states of the most dominant (or lowest) modes.

Balanced and modal truncation need an asymptotically stable full model (every pole with
Re < 0), the continued fraction a G finite at s = 0 (K nonsingular, for the time moments): a
model with rigid-body modes (singular K) is refused by all three, an undamped one by bt and
modal, with a one-line ReductionError. python-control is not used.

:func:`robustness` implements the point of the seed (reduction under parameter variation) and
:func:`frequency_error` the error measures. Frequencies in Hz unless a name says rad/s.

Modules (each imports only those above it):

* :mod:`.errors` -- ReductionError;
* :mod:`.polynomials` -- exact polynomial and power-series arithmetic (Fractions);
* :mod:`.rational` -- G as num/den (exact, float, or refused);
* :mod:`.transfer` -- TransferFunction, transfer_function, the series about 0 and infinity;
* :mod:`.reduced` -- ReducedModel and the canonical realization of a num/den;
* :mod:`.frequency` -- band, peaks, phase crossovers, matching points, band error, gain margin;
* :mod:`.cauer` -- the seed's expansions, remainder fit and back-substitution (Eq. 1-11);
* :mod:`.continued_fraction` -- reduce_cf on a TransferFunction;
* :mod:`.cf_search` -- reduce_cf_search (terms and points chosen);
* :mod:`.truncation` -- balanced and modal truncation;
* :mod:`.methods` -- METHODS and reduce();
* :mod:`.robustness` -- reduction under parameter variation, closed-loop poles.
"""
# the public API (__all__) and, for direct use, the constants, METHODS and the helpers the
# tests and benchmarks call
from .cauer import back_substitute, cauer_routh, cauer_series  # noqa: F401
from .cf_search import reduce_cf_search
from .continued_fraction import default_cf_terms, reduce_cf
from .errors import ReductionError
from .frequency import (  # noqa: F401
    crossover_grid,
    frequency_error,
    gain_margin,
    phase_crossovers,
    select_frequencies,
)
from .methods import METHODS, reduce  # noqa: F401
from .polynomials import series_quotient  # noqa: F401
from .rational import MAX_EXACT_DOF, MAX_FLOAT_STATES, RATIONAL_RTOL, Rational  # noqa: F401
from .reduced import ReducedModel
from .robustness import closed_loop_poles, robustness
from .transfer import (  # noqa: F401
    ZERO_TOL,
    TransferFunction,
    accepts_system,
    as_transfer_function,
    transfer_function,
)
from .truncation import balanced_truncation, hankel_singular_values, modal_truncation

__all__ = ["TransferFunction", "as_transfer_function", "Rational", "ReducedModel", "ReductionError",
           "transfer_function", "reduce", "reduce_cf", "balanced_truncation",
           "modal_truncation", "hankel_singular_values", "reduce_cf_search", "cauer_routh",
           "cauer_series",
           "select_frequencies", "default_cf_terms", "frequency_error", "gain_margin",
           "phase_crossovers", "closed_loop_poles", "robustness"]
