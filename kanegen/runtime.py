"""Stage 5, the runtime: a thin, checked Python face on the compiled kernels.

:class:`CompiledModel` wraps a compiled model's kernels (kanegen.kernel_wrapper.Kernels over
its ``_kernels`` extension, metadata.json beside it): names and defaults, the mass
matrix and forcing (total and by kind), ``rhs`` in ``solve_ivp``'s argument order with its exact
Jacobian (complex step through the same kernels), the linear matrices, body point kinematics,
energies, and every kernel entry point the simulation layer uses (nothing else touches the
extension). :func:`kanegen.simulation.simulate` integrates it. Units are SI; angles in rad."""
from __future__ import annotations

import threading

import numpy as np

from .errors import InputError, did_you_mean


class CompiledModel:
    """A compiled kanegen model.

    Attributes: ``name``, ``coordinates`` (list of n names), ``parameters`` (name -> default),
    ``inputs`` (input channel names), ``bodies``, ``kinds`` (generalized-force kinds),
    ``effects``. State vectors are x = (q, u) with u = dq/dt.
    """

    def __init__(self, kernels):
        self.kernels = kernels
        meta = kernels.METADATA
        self.metadata = meta
        self.name = meta["name"]
        self.description = meta["description"]
        self.coordinates = list(meta["coordinates"])
        self.parameters = dict(zip(meta["parameters"], meta["defaults"], strict=False))
        self.units = dict(zip(meta["parameters"], meta["units"], strict=False))
        self.inputs = list(meta["inputs"])
        self.outputs = {o["name"]: o for o in meta.get("outputs", [])}
        self.bodies = list(meta["bodies"])
        self.kinds = list(meta["kinds"])
        self.effects = list(meta["effects"])
        self.n = len(self.coordinates)
        self._n_in = max(len(self.inputs), 1)
        self._p_default = np.array(meta["defaults"] or [0.0], dtype=float)
        self._rhs_default = kernels.Rhs(self._p_default)   # rhs(t, x) with the defaults
        self.rods = dict(meta.get("rods", {}))   # elastic rods: mode families per rod
        self._rod_lengths = {}                    # (rod, parameters) -> (length, offset), m
        self._per_parameters = {}                 # equilibria and linearisations (LRU)
        self._per_parameters_lock = threading.Lock()   # fits simulate from two threads

    def coordinate_unit(self, coordinate: str) -> str:
        """The unit of a coordinate: m (a translation, a rod's mode) or rad (a rotation); "m
        or rad" for a model folder generated without the coordinates' kinds."""
        from .model.description import COORDINATE_UNITS, GENERIC_UNIT
        kinds = self.metadata.get("coordinate_kinds", [])
        i = self.coordinates.index(coordinate)
        return COORDINATE_UNITS.get(kinds[i], GENERIC_UNIT) if i < len(kinds) else GENERIC_UNIT

    def __repr__(self):
        return (f"<kanegen model '{self.name}': {self.n} coordinates, {len(self.bodies)} bodies, "
                f"{len(self.parameters)} parameters, inputs {self.inputs}>")

    # -- argument checking ---------------------------------------------------------------
    def param_vector(self, params=None) -> np.ndarray:
        """Parameter vector from defaults and a dict of overrides (or a full array)."""
        if params is None:
            return self._p_default.copy()
        if isinstance(params, dict):
            p = self._p_default.copy()
            names = list(self.parameters)
            for k, v in params.items():
                if k not in self.parameters:
                    raise InputError(f"model '{self.name}' has no parameter '{k}'"
                                     f"{did_you_mean(k, names)}; parameters: {', '.join(names)}")
                v = float(v)
                if not np.isfinite(v):
                    raise InputError(f"parameter '{k}' must be finite, got {v}")
                p[names.index(k)] = v
            # the model file's checks on the values given (ModelError)
            from .model.checks import check_parameter_values
            check_parameter_values(self.metadata, dict(zip(names, p, strict=True)), params)
            return p
        p = np.ascontiguousarray(params, dtype=float)
        if p.shape != (len(self.parameters),):
            raise InputError(f"expected {len(self.parameters)} parameter values "
                             f"({', '.join(self.parameters)}), got shape {p.shape}")
        return p if p.size else self._p_default.copy()

    def check_parameters(self, params=None) -> np.ndarray:
        """The parameter vector, after checking that its values make a physical model: the
        model file's checks (:meth:`param_vector`, a :class:`ModelError` naming the body and
        the parameters) and a mass matrix that is positive definite at the rest position.
        Raises :class:`InputError` when it is not."""
        pv = self.param_vector(params)
        M = self.mass_matrix(self.rest_position(pv), p=pv)
        try:
            if not np.all(np.isfinite(M)):
                raise np.linalg.LinAlgError
            np.linalg.cholesky(M)
        except np.linalg.LinAlgError:
            raise InputError(f"model '{self.name}': with these parameters the mass matrix is not "
                             "positive definite at the rest position (a coordinate moves no "
                             "mass or inertia, or values are negative)") from None
        return pv

    def checked(self, x, n, what) -> np.ndarray:
        """``x`` as a float array of ``n`` values (a dict: coordinate name -> value, the rest
        0), or one InputError naming ``what``."""
        if isinstance(x, dict):
            names = self.coordinates
            out = np.zeros(n)
            for k, v in x.items():
                if k not in names:
                    raise InputError(f"unknown coordinate '{k}'{did_you_mean(k, names)} in {what}")
                out[names.index(k)] = v
            return out
        a = np.ascontiguousarray(x, dtype=float).ravel()
        if a.shape != (n,):
            raise InputError(f"{what} must have {n} entries ({', '.join(self.coordinates)}), "
                             f"got {a.size}")
        return a

    def input_vector(self, t, p, inputs=None) -> np.ndarray:
        """Input channels at time t: the model's time laws, or ``inputs`` (array, dict of
        name -> value or callable of t, or a callable of t returning the array)."""
        out = np.zeros(self._n_in)
        if inputs is None or isinstance(inputs, dict):
            self.kernels.inputs(float(t), p, out)
        if inputs is None:
            return out
        if callable(inputs):
            val = np.asarray(inputs(t), dtype=float).ravel()
            if val.size != len(self.inputs):
                raise InputError(f"inputs(t) must return {len(self.inputs)} values "
                                 f"({', '.join(self.inputs)}), got {val.size}")
            out[:val.size] = val
            return out
        if isinstance(inputs, dict):
            for k, v in inputs.items():
                if k not in self.inputs:
                    raise InputError(f"model '{self.name}' has no input '{k}'"
                                     f"{did_you_mean(k, self.inputs)}; inputs: "
                                     f"{', '.join(self.inputs) or 'none'}")
                out[self.inputs.index(k)] = v(t) if callable(v) else float(v)
            return out
        val = np.asarray(inputs, dtype=float).ravel()
        if val.size not in (len(self.inputs), self._n_in):   # _n_in: padded, as returned here
            raise InputError(f"expected {len(self.inputs)} input values "
                             f"({', '.join(self.inputs) or 'none'}), got {val.size}")
        out[:val.size] = val
        return out

    # -- equations -------------------------------------------------------------------------
    def mass_matrix(self, q, p=None, t=0.0) -> np.ndarray:
        """Generalized mass matrix M(q) (n x n; kg, kg m, kg m^2)."""
        out = np.empty((self.n, self.n))
        self.kernels.mass_matrix(self.checked(q, self.n, "q"), self.param_vector(p), float(t), out)
        return out

    def forcing(self, q, u, t=0.0, p=None, inputs=None) -> np.ndarray:
        """Generalized force F(q, u, t) of M du/dt = F (n; N or N m)."""
        pv = self.param_vector(p)
        out = np.empty(self.n)
        self.kernels.forcing(self.checked(q, self.n, "q"), self.checked(u, self.n, "u"),
                             float(t), pv, self.input_vector(t, pv, inputs), out)
        return out

    def forcing_terms(self, q, u, t=0.0, p=None, inputs=None) -> dict:
        """F split by kind (gravity, velocity, base_motion, applied, spring, damper, ...)."""
        pv = self.param_vector(p)
        out = np.empty((len(self.kinds), self.n))
        self.kernels.forcing_terms(self.checked(q, self.n, "q"), self.checked(u, self.n, "u"),
                                   float(t), pv, self.input_vector(t, pv, inputs), out)
        return {k: out[i].copy() for i, k in enumerate(self.kinds)}

    def joint_law_remainder(self, p=None, q0=None):
        """The part of the joint laws a linearisation drops: g(q, u) = F_laws(q, u) - F_laws(q0,
        0) - their first-order terms, F_laws the friction, cubic-spring, quadratic-damper,
        backlash and bilinear-spring forces (N or N m; each coordinate's law acts on its own
        q_i, u_i only), q0 the equilibrium unless given. The small-oscillation model with
        nonlinear joint laws is M0 x'' + C x' + K x = B w + g. Returns g (the coordinates where
        g is not identically zero), or None when the model has no such law with a nonzero
        parameter. The result is callable, g(q, u), and holds ``active`` (coordinate indices),
        ``q0``, ``F0``, ``kd``, ``cd`` (the laws at the equilibrium and their slopes, exact;
        at a kink the side of increasing q or u: see :mod:`kanegen.joint_laws`)."""
        from .joint_laws import joint_law_remainder
        pv = self.param_vector(p)
        q0 = self.equilibrium(pv) if q0 is None else np.asarray(q0, dtype=float)
        return joint_law_remainder(self, pv, q0)

    def rhs(self, t, x, p=None, inputs=None) -> np.ndarray:
        """dx/dt for x = (q, u): (u, M^-1 F). With the default parameters and the model's own
        time laws one compiled call (no parameter or input vector made per call)."""
        if inputs is None:
            if p is None:
                return self._rhs_default(t, x)
            if isinstance(p, np.ndarray):   # read in place (its length checked in C)
                return self.kernels.rhs_at(t, x, p)
        pv = self.param_vector(p)
        out = np.empty(2 * self.n)
        self.kernels.rhs_inputs(float(t), self.checked(x, 2 * self.n, "x"), pv,
                                self.input_vector(t, pv, inputs), out)
        return out

    def rhs_function(self, p=None, inputs=None):
        """A fast ``f(t, x)`` for ``scipy.integrate.solve_ivp`` (nonlinear model)."""
        pv = self.param_vector(p)
        if inputs is None:
            return self.kernels.Rhs(pv)
        n2 = 2 * self.n
        kern = self.kernels

        def f(t, x):
            out = np.empty(n2)
            kern.rhs_inputs(t, np.ascontiguousarray(x, dtype=float), pv,
                            self.input_vector(t, pv, inputs), out)
            return out
        return f

    def jacobian(self, t, x, p=None, inputs=None, exact=True) -> np.ndarray:
        """d(rhs)/dx (2n x 2n): exact to rounding, by complex step through the kernels; or,
        with ``exact=False``, by central differences of the real kernels in one C loop
        (relative error about 1e-8: for estimates such as simulate's integrability check,
        without compiling the complex-step copy of a model built on demand)."""
        pv = self.param_vector(p)
        x = self.checked(x, 2 * self.n, "x")
        w = self.input_vector(t, pv, inputs)
        n2 = 2 * self.n
        J = np.empty((n2, n2))
        if exact:
            self.kernels.rhs_jacobian(float(t), x, pv, w, J)
            return J
        h = 1e-6 * np.maximum(1.0, np.abs(x))
        X = np.repeat(x[None, :], 2 * n2, axis=0)
        X[np.arange(n2), np.arange(n2)] += h
        X[n2 + np.arange(n2), np.arange(n2)] -= h
        out = np.empty_like(X)
        self.kernels.rhs_trajectory(np.full(2 * n2, float(t)), X, pv,
                                    np.repeat(w[None, :], 2 * n2, axis=0), out)
        J[:] = ((out[:n2] - out[n2:]) / (2 * h)[:, None]).T
        return J

    def jacobian_function(self, p=None, inputs=None):
        return lambda t, x: self.jacobian(t, x, p, inputs)

    def jacobian_into(self, t, x, pv, w, out):
        """d(rhs)/dx into ``out`` (2n x 2n) with the inputs ``w`` given (no checks: the inner
        loop of an implicit integrator)."""
        self.kernels.rhs_jacobian(float(t), np.ascontiguousarray(x, dtype=float), pv, w, out)

    def breakpoints(self, p=None) -> np.ndarray:
        """Sorted times (s) where one of the model's input laws jumps or kinks (pulse edges,
        sweep ends, table samples): an integration restarts there."""
        return self.kernels.breakpoints(self.param_vector(p))

    def dopri_samples(self, grid, x0, pv, w, flags, rtol, atol, max_steps, bound2, out):
        """The generated Dormand-Prince 5(4) integrator on ``grid`` (s), every step ending on a
        grid time: (status, time reached, rhs evaluations); see the wrapper's ``integrate``."""
        return self.kernels.integrate(np.ascontiguousarray(grid), np.ascontiguousarray(x0), pv,
                                      w, flags, rtol, atol, 0.0, max_steps, bound2, out)

    def joint_law_samples(self, *args):
        """The exponential integrator of the small-oscillation model with nonlinear joint laws
        (the wrapper's ``integrate_laws``): status, states in ``out``."""
        return self.kernels.integrate_laws(*args)

    def per_parameters(self, kind, pv, compute):
        """``compute()`` once per (kind, parameter vector), kept in the model's small LRU of
        what depends on the parameters only (equilibria, linearisations, simulation
        workspaces): a fit simulates many initial states with one parameter vector."""
        key = (kind, np.asarray(pv, dtype=float).tobytes())
        with self._per_parameters_lock:
            if key in self._per_parameters:
                return self._remember(key)
        value = compute()    # outside the lock: it may ask for another entry (an equilibrium)
        with self._per_parameters_lock:
            return self._remember(key, value)

    # -- linearisation -----------------------------------------------------------------------
    def linearize(self, q0=None, p=None, t=0.0):
        """Small-oscillation matrices about (q0, u = 0): M0 x'' + C x' + K x = B w(t).

        K = -dF/dq, C = -dF/du, B = dF/dw (w the input channels), all exact (complex step).
        q0 defaults to the static equilibrium (:meth:`equilibrium`).

        >>> import kanegen
        >>> lin = kanegen.load("pendulum").linearize()
        >>> lin.K, lin.M                      # m g l (N m/rad), m l^2 (kg m^2)
        (array([[9.81]]), array([[1.]]))
        >>> print(f"{lin.undamped_modes()[0][0]:.4f} Hz")   # sqrt(g/l) / (2 pi)
        0.4985 Hz
        """
        pv = self.param_vector(p)
        if q0 is None:   # about the equilibrium: one linearisation per parameter vector
            return self.per_parameters(("linearize", float(t)), pv, lambda: self._linearize_at(
                self.equilibrium(p=pv, t=t), pv, t))
        return self._linearize_at(self.checked(q0, self.n, "q0"), pv, t)

    def _linearize_at(self, q0, pv, t):
        from .linear import LinearModel
        n = self.n
        K, C, B = np.empty((n, n)), np.empty((n, n)), np.empty((n, self._n_in))
        self.kernels.linear_matrices(np.ascontiguousarray(q0, dtype=float), float(t), pv, K, C, B)
        B = B[:, :len(self.inputs)].copy()
        M0 = self.mass_matrix(q0, pv, t)
        return LinearModel(M0, C, K, B, q0, list(self.coordinates), list(self.inputs), self.name)

    PER_PARAMETER_CACHE = 32   # parameter vectors whose equilibrium and linearisation are kept

    def _remember(self, key, value=None):
        """A small LRU of what depends on the parameter vector only: a fit simulates many
        initial states (and Jacobian columns) with one parameter vector. Called with the
        lock held: two threads evicting at once broke the dictionary's iteration (a
        250,000-sample diagnosis)."""
        cache = self._per_parameters
        if value is None:
            value = cache.pop(key)
        cache[key] = value
        while len(cache) > self.PER_PARAMETER_CACHE:
            cache.pop(next(iter(cache)))
        return value

    def rest_position(self, p=None) -> np.ndarray:
        """Coordinates at the springs' rest values (m or rad)."""
        out = np.empty(self.n)
        self.kernels.rest_position(self.param_vector(p), out)
        return out

    def equilibrium(self, p=None, t=0.0, q_guess=None) -> np.ndarray:
        """Static equilibrium F(q, 0, t) = 0 with zero inputs, from the rest position."""
        pv = self.param_vector(p)
        if q_guess is None:
            return self.per_parameters(("equilibrium", float(t)), pv,
                                       lambda: self._equilibrium(pv, t, None)).copy()
        return self._equilibrium(pv, t, q_guess)

    def _equilibrium(self, pv, t, q_guess):
        from scipy.optimize import root
        q_start = self.rest_position(pv) if q_guess is None else self.checked(q_guess, self.n, "q")
        zero_in = np.zeros(self._n_in)
        out = np.empty(self.n)
        u0 = np.zeros(self.n)

        def residual(q):
            self.kernels.forcing(np.ascontiguousarray(q), u0, float(t), pv, zero_in, out)
            return out.copy()
        r0 = residual(q_start)
        if np.max(np.abs(r0)) == 0.0:
            return q_start
        scale = max(1.0, np.max(np.abs(r0)))
        n = self.n
        K, C, B = np.empty((n, n)), np.empty((n, n)), np.empty((n, self._n_in))

        def jac(q):  # dF/dq = -K, exact
            self.kernels.linear_matrices(np.ascontiguousarray(q), float(t), pv, K, C, B)
            return -K
        # Newton with the exact Jacobian first (one step for a linear model, e.g. a rotating
        # rod's centrifugal stretch), the trust-region hybrid method as the fallback
        q = q_start.copy()
        for _ in range(30):
            r = residual(q)
            if np.max(np.abs(r)) <= 1e-11 * scale:
                return q
            try:
                step = np.linalg.solve(jac(q), -r)
            except np.linalg.LinAlgError:
                break
            if not np.all(np.isfinite(step)):
                break
            q = q + step
        sol = root(residual, q_start, jac=jac, method="hybr", tol=1e-13)
        if not sol.success or np.max(np.abs(residual(sol.x))) > 1e-8 * scale:
            q = self._settle(residual, jac, q_start, pv, t, scale)
            if q is not None:
                return q
            raise InputError(f"model '{self.name}': no static equilibrium found from the rest "
                             f"position ({sol.message}); pass q0 explicitly")
        return sol.x

    def _settle(self, residual, jac, q, pv, t, scale, iterations=200):
        """The equilibrium by pseudo-transient continuation, when Newton and the hybrid
        method fail on a force with no slope at the start (a load inside a backlash's gap):
        implicit Euler steps of the overdamped motion M q' = F(q) with a pseudo time step
        delta (s^2), (M / delta - dF/dq) dq = F, the first step 1 % of the coordinates' scale,
        delta grown as the residual falls (switched evolution relaxation) -- Newton's steps in
        the end. None when it does not settle."""
        M = self.mass_matrix(q, pv, t)
        r = residual(q)
        delta = 1e-2 * (1.0 + np.max(np.abs(q))) / np.max(np.abs(np.linalg.solve(M, r)))
        for _ in range(iterations):
            try:
                step = np.linalg.solve(M / delta - jac(q), r)
            except np.linalg.LinAlgError:
                return None
            q = q + step
            r_new = residual(q)
            if not np.all(np.isfinite(r_new)):
                return None
            if np.max(np.abs(r_new)) <= 1e-11 * scale:
                return q
            delta *= min(10.0, np.max(np.abs(r)) / max(np.max(np.abs(r_new)), 1e-300))
            r = r_new
        return None

    # -- kinematics, energy ---------------------------------------------------------------
    def body_states(self, q, u=None, qdd=None, t=0.0, p=None, inputs=None) -> dict:
        """Per body, in ground axes: 'position' (nb x 3, m) and 'rotation' (nb x 3 x 3, body ->
        ground) relative to the base; 'angular_velocity', 'velocity' of the body origin
        relative to the base; 'angular_acceleration', 'acceleration' absolute (include the
        ground's acceleration, not gravity)."""
        nb = len(self.bodies)
        pv = self.param_vector(p)
        q = self.checked(q, self.n, "q")
        u = np.zeros(self.n) if u is None else self.checked(u, self.n, "u")
        qdd = np.zeros(self.n) if qdd is None else self.checked(qdd, self.n, "qdd")
        pos, R = np.empty((nb, 3)), np.empty((nb, 9))
        vel, acc = np.empty((nb, 6)), np.empty((nb, 6))
        self.kernels.body_states(q, u, qdd, float(t), pv, self.input_vector(t, pv, inputs), pos,
                                 R, vel, acc)
        return {"position": pos, "rotation": R.reshape(nb, 3, 3), "angular_velocity": vel[:, :3],
                "velocity": vel[:, 3:], "angular_acceleration": acc[:, :3],
                "acceleration": acc[:, 3:]}

    def _along(self, t, q, u, qdd, p, inputs) -> tuple:
        """(pv, t, q, u, qdd, inputs) of a trajectory as the body kernels take them:
        contiguous, samples x n (qdd zero when None), the inputs sampled at t."""
        pv = self.param_vector(p)
        t = np.ascontiguousarray(t, dtype=float)
        N = len(t)
        q = np.ascontiguousarray(q, dtype=float).reshape(N, self.n)
        u = np.ascontiguousarray(u, dtype=float).reshape(N, self.n)
        qdd = np.zeros((N, self.n)) if qdd is None else \
            np.ascontiguousarray(qdd, dtype=float).reshape(N, self.n)
        return pv, t, q, u, qdd, np.ascontiguousarray(self.input_samples(t, pv, inputs))

    def body_states_along(self, t, q, u, qdd=None, p=None, inputs=None) -> dict:
        """:meth:`body_states` at every sample of a trajectory (q, u, qdd: len(t) x n), in one
        C loop: each entry with the samples first (len(t) x nb x ...)."""
        pv, t, q, u, qdd, w = self._along(t, q, u, qdd, p, inputs)
        N, nb = len(t), len(self.bodies)
        pos, R = np.empty((N, nb, 3)), np.empty((N, nb, 9))
        vel, acc = np.empty((N, nb, 6)), np.empty((N, nb, 6))
        self.kernels.body_states_trajectory(t, q, u, qdd, pv, w, pos, R, vel, acc)
        return {"position": pos, "rotation": R.reshape(N, nb, 3, 3),
                "angular_velocity": vel[:, :, :3], "velocity": vel[:, :, 3:],
                "angular_acceleration": acc[:, :, :3], "acceleration": acc[:, :, 3:]}

    def body_point(self, body, point, q, u=None, qdd=None, t=0.0, p=None, inputs=None) -> dict:
        """Position, velocity (relative to the base) and absolute acceleration of a point fixed
        in a body (point in body axes, m; on a rod the section (x, 0, 0), deformed), in ground
        axes: one sample of :meth:`point_trajectory`."""
        q = self.checked(q, self.n, "q")
        u = np.zeros(self.n) if u is None else self.checked(u, self.n, "u")
        qdd = np.zeros(self.n) if qdd is None else self.checked(qdd, self.n, "qdd")
        s = self.point_trajectory(body, point, [float(t)], q[None], u[None], qdd[None], p,
                                  inputs)
        return {k: v[0] for k, v in s.items()}

    def input_samples(self, t, p=None, inputs=None) -> np.ndarray:
        """Input channels at every time of ``t``: (len(t), padded input count); measured
        inputs given as :class:`~kanegen.inputs.SampledInputs` on ``t`` are used as they
        are, the others come from :meth:`input_vector`."""
        from .inputs import SampledInputs
        pv = self.param_vector(p)
        t = np.asarray(t, dtype=float)
        on_grid = inputs.on_grid(self, t) if isinstance(inputs, SampledInputs) else None
        if on_grid is not None and on_grid[1] is None:
            return on_grid[0]
        w = np.array([self.input_vector(tk, pv, inputs) for tk in t]).reshape(len(t), -1)
        return w

    def point_trajectory(self, body, point, t, q, u, qdd=None, p=None, inputs=None) -> dict:
        """:meth:`body_point` along a trajectory: q, u, qdd (len(t), n) -> 'position',
        'velocity' (relative to the base), 'acceleration' (absolute), each (len(t), 3) in ground
        axes (m, m/s, m/s^2). The kernels run in one C loop over the samples."""
        return self.points_along([(body, point)], t, q, u, qdd, p, inputs)[0]

    def points_along(self, points, t, q, u, qdd=None, p=None, inputs=None) -> list:
        """:meth:`point_trajectory` of several (body, point) pairs from one pass of the body
        kernels over the trajectory (they compute every body's state at once: a record's
        accelerometers cost one pass, not one each)."""
        for body, _ in points:
            if body not in self.bodies:
                raise InputError(f"model '{self.name}' has no body '{body}'"
                                 f"{did_you_mean(body, self.bodies)}")
        pv, t, q, u, qdd, w = self._along(t, q, u, qdd, p, inputs)
        N, nb = len(t), len(self.bodies)
        # in chunks through buffers that stay in cache: every body's states over a whole
        # record are 192 bytes a body a sample (240 MB for 250,000 samples of 5 bodies, whose
        # first touch alone cost more than the kernels)
        chunk = min(N, POINT_CHUNK)
        pos, R = np.empty((chunk, nb, 3)), np.empty((chunk, nb, 9))
        vel, acc = np.empty((chunk, nb, 6)), np.empty((chunk, nb, 6))
        out = [{k: np.empty((N, 3)) for k in ("position", "velocity", "acceleration")}
               for _ in points]
        for a in range(0, N, max(chunk, 1)):
            b = min(N, a + chunk)
            m = b - a
            self.kernels.body_states_trajectory(t[a:b], q[a:b], u[a:b], qdd[a:b], pv, w[a:b],
                                                pos[:m], R[:m], vel[:m], acc[:m])
            for (body, point), o in zip(points, out, strict=True):
                one = self._point_of(body, point, q[a:b], u[a:b], qdd[a:b], pv, pos[:m], R[:m],
                                     vel[:m], acc[:m])
                for k, v in one.items():
                    o[k][a:b] = v
        return out

    def _point_of(self, body, point, q, u, qdd, pv, pos, R, vel, acc) -> dict:
        """One point's samples from the bodies' states along a trajectory."""
        N, k = len(q), self.bodies.index(body)
        R = R[:, k].reshape(N, 3, 3)
        w_, al = vel[:, k, :3], acc[:, k, :3]
        if body in self.rods:   # a rod's material section at x = point[0], deformed
            if abs(point[1]) > 0 or abs(point[2]) > 0:
                raise InputError(f"a point on rod '{body}' is a section (x, 0, 0), got "
                                 f"{list(point)}")
            rows = self.section_shapes(body, float(point[0]), pv)
            _, offset = self.rod_length(body, pv)
            loc = [np.zeros((N, 3)) for _ in range(3)]
            for j, v in enumerate((q, u, qdd)):
                loc[j][:, :2] = v @ rows.T
            loc[0][:, 0] += offset + point[0]
            c, cv, ca = (np.einsum("kij,kj->ki", R, v) for v in loc)
            return {"position": pos[:, k] + c,
                    "velocity": vel[:, k, 3:] + np.cross(w_, c) + cv,
                    "acceleration": acc[:, k, 3:] + np.cross(al, c) +
                    np.cross(w_, np.cross(w_, c)) + 2 * np.cross(w_, cv) + ca}
        if not np.any(point):   # the body's origin (an accelerometer's usual place)
            return {"position": pos[:, k], "velocity": vel[:, k, 3:],
                    "acceleration": acc[:, k, 3:]}
        c = R @ np.asarray(point, dtype=float)
        w_c = np.cross(w_, c)
        return {"position": pos[:, k] + c, "velocity": vel[:, k, 3:] + w_c,
                "acceleration": acc[:, k, 3:] + np.cross(al, c) + np.cross(w_, w_c)}

    def accelerations(self, t, q, u, p=None, inputs=None) -> np.ndarray:
        """qdd = M^-1 F along a trajectory (len(t), n), in one C loop."""
        pv = self.param_vector(p)
        t = np.ascontiguousarray(t, dtype=float)
        x = np.ascontiguousarray(np.hstack([np.reshape(q, (len(t), self.n)),
                                            np.reshape(u, (len(t), self.n))]))
        w = np.ascontiguousarray(self.input_samples(t, pv, inputs))
        out = np.empty((len(t), 2 * self.n))
        self.kernels.rhs_trajectory(t, x, pv, w, out)
        return out[:, self.n:]

    def rod_length(self, rod, p=None) -> tuple:
        """(length, offset) of a rod in m for the parameters p."""
        from .model.expressions import evaluate
        pv = self.param_vector(p)
        key = (rod, pv.tobytes())
        cache = self._rod_lengths
        if key not in cache:
            meta = self.rods[rod]
            values = dict(zip(self.parameters, pv, strict=False))
            cache[key] = tuple(evaluate(meta[k], values) for k in ("length", "offset"))
        return cache[key]

    def section_shapes(self, rod, x, p=None) -> tuple:
        """Rows of d(section displacement)/dq at section x (m) of a rod, in the rod's axes:
        (axial row, transverse row), each an n-vector (the field is linear in q)."""
        from .derive.modes import ModeFamily
        meta = self.rods[rod]
        length, _ = self.rod_length(rod, p)
        if not -1e-12 <= x <= length * (1 + 1e-12):
            raise InputError(f"section x = {x:g} m is outside rod '{rod}' (0 .. {length:g} m)")
        phi = ModeFamily(meta["family"], tuple(meta["indices"])).values(x / length)[:, 0]
        rows = np.zeros((2, self.n))
        for row, names in ((0, meta["u"]), (1, meta["v"])):
            for a, c in enumerate(names):
                rows[row, self.coordinates.index(c)] = phi[a]
        return rows

    def energy(self, q, u, p=None, t=0.0) -> dict:
        """'kinetic' (relative to the base), 'gravity' and 'spring' potential energies (J)."""
        out = np.empty(3)
        self.kernels.energy(self.checked(q, self.n, "q"), self.checked(u, self.n, "u"), float(t),
                            self.param_vector(p), out)
        return {"kinetic": float(out[0]), "gravity": float(out[1]), "spring": float(out[2]),
                "total": float(out.sum())}


POINT_CHUNK = 4096   # samples a pass of the body kernels covers (see points_along)
