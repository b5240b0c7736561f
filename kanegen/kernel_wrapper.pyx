# cython: language_level=3, boundscheck=False, wraparound=False, initializedcheck=False
"""Stage 5, the runtime's compiled half: one wrapper for the kernels of every compiled model.

A compiled model is plain C: its extension ``_kernels`` exports a table of entry points
(``templates/kg_table.h``) in a capsule, and ``_kernels_cs`` the complex-step copy. This module
is compiled once with kanegen and calls any model's table, so a model build compiles no Cython
(a per-model wrapper was 1.5 MB of C and a third of a build) and the complex copy is compiled
only when a derivative is first asked for.

:class:`Kernels` has the entry points kanegen.runtime.CompiledModel calls; every array is
checked for its length before the C sees it (a wrong length is a ValueError, never a write out
of bounds). Units: SI, as in kg_table.h.
"""
from cpython.pycapsule cimport PyCapsule_GetPointer, PyCapsule_IsValid

import numpy as np

cimport numpy as cnp

cnp.import_array()

cdef extern from "kg_table.h":
    int KG_ABI
    ctypedef struct kg_real_table:
        int abi, nq, nb, np, nin, nkind, nbreak
        const char *sources_sha256
        void (*inputs)(double t, const double *p, double *inputs) noexcept nogil
        void (*mass_matrix)(const double *q, const double *p, double t, double *M) noexcept nogil
        void (*forcing)(const double *q, const double *u, double t, const double *p,
                        const double *inputs, double *F) noexcept nogil
        void (*forcing_terms)(const double *q, const double *u, double t, const double *p,
                              const double *inputs, double *terms) noexcept nogil
        void (*rhs)(double t, const double *x, const double *p, const double *inputs,
                    double *dx) noexcept nogil
        void (*body_states)(const double *q, const double *u, const double *qdd, double t,
                            const double *p, const double *inputs, double (*pos)[3],
                            double (*R)[9], double (*vel)[6], double (*acc)[6]) noexcept nogil
        int (*breakpoints)(const double *p, double *out) noexcept nogil
        void (*energy)(const double *q, const double *u, double t, const double *p,
                       double *out) noexcept nogil
        void (*rest_position)(const double *p, double *q) noexcept nogil
        int (*integrate)(const double *grid, int n_grid, const double *x0, const double *p,
                         const double *w, const int *sampled, double rtol, double atol,
                         double h0, int max_steps, double bound2, double *out, double *t_fail,
                         long *n_rhs) noexcept nogil
        int (*integrate_laws)(int n_grid, int substeps, const double *x0, const double *p,
                              const double *w, int n_w, const double *Phi, const double *G0w,
                              const double *G1w, int n_active, const int *active,
                              const double *G0g, const double *G1g, const double *q0,
                              const double *F0, const double *kd, const double *cd,
                              double tol, int max_iter, double bound2,
                              double *out) noexcept nogil
        void (*joint_laws)(const double *q, const double *u, const double *p,
                           double *out) noexcept nogil
    ctypedef struct kg_complex_table:
        int abi, nq, nin
        const char *sources_sha256
        void (*forcing)(const double *q, const double *u, double t, const double *p,
                        const double *inputs, double *F) noexcept nogil
        void (*rhs)(double t, const double *x, const double *p, const double *inputs,
                    double *dx) noexcept nogil
        void (*mass_matrix)(const double *q, const double *p, double t, double *M) noexcept nogil
        void (*rhs_jacobian)(double t, const double *x, const double *p, const double *inputs,
                             double *jac) noexcept nogil
        void (*linear_matrices)(const double *q0, double t, const double *p, double *K,
                                double *C, double *B) noexcept nogil
        void (*joint_law_slopes)(const double *q0, const double *p, double *kd,
                                 double *cd) noexcept nogil

ABI = KG_ABI


cdef inline void _length(str what, Py_ssize_t got, Py_ssize_t want) except *:
    if got != want:
        raise ValueError(f"{what} needs {want} values, got {got}")


cdef inline void _shape(str what, Py_ssize_t rows, Py_ssize_t cols, Py_ssize_t want_rows,
                        Py_ssize_t want_cols) except *:
    if rows != want_rows or cols != want_cols:
        raise ValueError(f"{what} needs shape ({want_rows}, {want_cols}), got ({rows}, {cols})")


def affine_recursion(const double[:, ::1] Phi, const double[:, ::1] v, const double[::1] y0,
                     double[:, ::1] out):
    """out[0] = y0, out[k + 1] = Phi out[k] + v[k]: the exact solution of a linear system on a
    uniform grid (Phi the step's exponential, v the inputs' share of each step), in one C loop
    (a loop in Python cost 1.4 s for 60,000 samples of a 6-state system). Returns True when
    every value is finite."""
    cdef Py_ssize_t k, r, c, N = out.shape[0], n = Phi.shape[0]
    cdef double s
    cdef bint finite = True
    _shape("Phi", Phi.shape[0], Phi.shape[1], n, n)
    _shape("out", out.shape[0], out.shape[1], N, n)
    _length("y0", y0.shape[0], n)
    if N > 1:
        _shape("v", v.shape[0], v.shape[1], N - 1, n)
    if N == 0:
        return True
    with nogil:
        for r in range(n):
            out[0, r] = y0[r]
        for k in range(N - 1):
            for r in range(n):
                s = v[k, r]
                for c in range(n):
                    s = s + Phi[r, c] * out[k, c]
                out[k + 1, r] = s
                if not (s - s == 0.0):   # inf or NaN
                    finite = False
            if not finite:
                break
    return finite


cdef const void *_table(module, str capsule_name, str what) except NULL:
    table = getattr(module, "TABLE", None)
    name = capsule_name.encode()
    if table is None or not PyCapsule_IsValid(table, name):
        raise ImportError(f"{getattr(module, '__file__', module)} is not a kanegen {what} "
                          "extension (no table); rebuild the model")
    abi = getattr(module, "ABI", None)
    if abi != KG_ABI:
        raise ImportError(f"{getattr(module, '__file__', module)} was compiled for kanegen's "
                          f"kernel interface {abi}, this kanegen has {KG_ABI}; rebuild the model")
    return PyCapsule_GetPointer(table, name)


cdef inline const double *_doubles(object a, Py_ssize_t n):
    """The data of ``a`` when it is an ndarray of n C-contiguous float64 values, else NULL:
    read through numpy's C API, with no memoryview object (a typed memoryview and np.empty
    cost 0.2-0.4 us a call, most of the wrapper's time on a small model)."""
    if type(a) is not np.ndarray:
        return NULL
    cdef cnp.ndarray arr = <cnp.ndarray>a
    if cnp.PyArray_TYPE(arr) != cnp.NPY_DOUBLE or not cnp.PyArray_IS_C_CONTIGUOUS(arr) or \
            cnp.PyArray_NDIM(arr) != 1 or cnp.PyArray_SIZE(arr) != n:
        return NULL
    return <const double *>cnp.PyArray_DATA(arr)


cdef class Rhs:
    """dx/dt = rhs(t, x) for scipy.integrate.solve_ivp, inputs from the model's time laws. The
    parameters are the array given (not copied when it is contiguous doubles: changing it
    changes the rhs); each call returns a new array (solve_ivp keeps the last one)."""
    cdef const kg_real_table *t
    cdef object owner
    cdef double[::1] p
    cdef double[::1] inp
    cdef Py_ssize_t n2

    def __init__(self, Kernels kernels, p):
        self.owner = kernels          # keeps the model's extension loaded
        self.t = kernels.real
        self.p = np.ascontiguousarray(p, dtype=np.float64)
        _length("p", self.p.shape[0], max(self.t.np, 1))
        self.inp = np.zeros(max(self.t.nin, 1))
        self.n2 = 2 * self.t.nq

    def __call__(self, double t, x):
        return _rhs_call(self.t, t, x, &self.p[0], &self.inp[0], self.n2)


cdef object _vector_of(object x, Py_ssize_t n, str what):
    """x as a 1-D C-contiguous float64 array of n values (a copy when it is not one)."""
    xa = np.ascontiguousarray(x, dtype=np.float64)
    if xa.ndim != 1:
        raise ValueError(f"{what} needs {n} values in one dimension, got shape {xa.shape}")
    _length(what, xa.shape[0], n)
    return xa


cdef object _rhs_call(const kg_real_table *tab, double t, object x, const double *p,
                      double *inp, Py_ssize_t n2):
    """A new array dx/dt at (t, x), the inputs from the model's time laws (into ``inp``)."""
    cdef const double *xp = _doubles(x, n2)
    if xp == NULL:                      # a list, another dtype or layout: converted
        x = _vector_of(x, n2, "x")
        xp = <const double *>cnp.PyArray_DATA(<cnp.ndarray>x)
    cdef cnp.npy_intp dims = n2
    cdef cnp.ndarray out = cnp.PyArray_EMPTY(1, &dims, cnp.NPY_DOUBLE, 0)
    tab.inputs(t, p, inp)
    tab.rhs(t, xp, p, inp, <double *>cnp.PyArray_DATA(out))
    return out


cdef class Kernels:
    """The entry points of one compiled model.

    ``module``: its imported ``_kernels`` extension; ``metadata``: the model's metadata.json
    as a dict (names, defaults, units; not compiled in, so editing a default recompiles
    nothing); ``complex_loader``: a callable returning the ``_kernels_cs`` extension, called
    on the first derivative asked for (a build of the complex copy for a model compiled on
    demand)."""
    cdef const kg_real_table *real
    cdef const kg_complex_table *cplx
    cdef readonly object module
    cdef readonly object METADATA
    cdef object complex_loader
    cdef readonly int N_COORDINATES
    cdef readonly int N_INPUTS      # input vector length: the model's inputs, at least 1
    cdef int n_in       # input vector length, at least 1
    cdef int n_p        # parameter vector length, at least 1
    cdef double[::1] scratch_inputs   # rhs_at's inputs (used with the GIL held only)

    def __init__(self, module, metadata, complex_loader=None):
        self.real = <const kg_real_table *>_table(module, "kanegen.kg_real_table", "model")
        self.module = module
        self.METADATA = metadata
        self.complex_loader = complex_loader
        self.N_COORDINATES = self.real.nq
        self.n_in = self.real.nin
        self.n_p = self.real.np
        self.N_INPUTS = self.real.nin
        self.scratch_inputs = np.zeros(max(self.real.nin, 1))
        if len(metadata.get("coordinates", ())) != self.real.nq:
            raise ImportError(f"{getattr(module, '__file__', module)}: the metadata lists "
                              f"{len(metadata.get('coordinates', ()))} coordinates, the "
                              f"compiled kernels have {self.real.nq}; regenerate the model")
        if max(len(metadata.get("parameters", ())), 1) != self.real.np:
            raise ImportError(f"{getattr(module, '__file__', module)}: the metadata lists "
                              f"{len(metadata.get('parameters', ()))} parameters, the "
                              f"compiled kernels have {self.real.np}; regenerate the model")

    @property
    def SOURCES_SHA256(self):
        return self.real.sources_sha256.decode()

    @property
    def complex_loaded(self):
        """True once the complex-step copy is loaded (built, for an on-demand model)."""
        return self.cplx != NULL

    cdef int _complex(self) except -1:
        if self.cplx != NULL:
            return 0
        if self.complex_loader is None:
            raise RuntimeError("this model was loaded without its complex-step kernels")
        module = self.complex_loader()
        table = <const kg_complex_table *>_table(module, "kanegen.kg_complex_table",
                                                 "complex-step")
        if table.nq != self.real.nq or table.nin != self.real.nin or \
                table.sources_sha256.decode() != self.real.sources_sha256.decode():
            raise ImportError(f"{getattr(module, '__file__', module)} is the complex-step copy "
                              "of other sources than the loaded kernels; rebuild the model")
        self.cplx = table
        return 0

    def Rhs(self, p):
        """A solve_ivp callable rhs(t, x) with the parameter vector p."""
        return Rhs(self, p)

    def rhs_at(self, double t, x, p):
        """dx/dt at (t, x) with the parameter vector ``p`` (contiguous float64 arrays are read
        in place, others converted) and the inputs from the model's time laws: a new array."""
        cdef const double *pp = _doubles(p, self.n_p)
        if pp == NULL:
            p = _vector_of(p, self.n_p, "p")
            pp = <const double *>cnp.PyArray_DATA(<cnp.ndarray>p)
        return _rhs_call(self.real, t, x, pp, &self.scratch_inputs[0], 2 * self.real.nq)

    def inputs(self, double t, const double[::1] p, double[::1] out):
        """Input channels (N, N m, m/s^2) from the model's time laws at time t (s)."""
        _length("p", p.shape[0], self.n_p)
        _length("inputs", out.shape[0], self.n_in)
        self.real.inputs(t, &p[0], &out[0])

    def mass_matrix(self, const double[::1] q, const double[::1] p, double t,
                    double[:, ::1] out):
        cdef int n = self.real.nq
        _length("q", q.shape[0], n)
        _length("p", p.shape[0], self.n_p)
        _shape("M", out.shape[0], out.shape[1], n, n)
        self.real.mass_matrix(&q[0], &p[0], t, &out[0, 0])

    def forcing(self, const double[::1] q, const double[::1] u, double t, const double[::1] p,
                const double[::1] inp, double[::1] out):
        cdef int n = self.real.nq
        _length("q", q.shape[0], n)
        _length("u", u.shape[0], n)
        _length("p", p.shape[0], self.n_p)
        _length("inputs", inp.shape[0], self.n_in)
        _length("F", out.shape[0], n)
        self.real.forcing(&q[0], &u[0], t, &p[0], &inp[0], &out[0])

    def forcing_terms(self, const double[::1] q, const double[::1] u, double t,
                      const double[::1] p, const double[::1] inp, double[:, ::1] out):
        cdef int n = self.real.nq
        _length("q", q.shape[0], n)
        _length("u", u.shape[0], n)
        _length("p", p.shape[0], self.n_p)
        _length("inputs", inp.shape[0], self.n_in)
        _shape("terms", out.shape[0], out.shape[1], self.real.nkind, n)
        self.real.forcing_terms(&q[0], &u[0], t, &p[0], &inp[0], &out[0, 0])

    def rhs_inputs(self, double t, const double[::1] x, const double[::1] p,
                   const double[::1] inp, double[::1] out):
        cdef int n2 = 2 * self.real.nq
        _length("x", x.shape[0], n2)
        _length("p", p.shape[0], self.n_p)
        _length("inputs", inp.shape[0], self.n_in)
        _length("dx", out.shape[0], n2)
        self.real.rhs(t, &x[0], &p[0], &inp[0], &out[0])

    def body_states(self, const double[::1] q, const double[::1] u, const double[::1] qdd,
                    double t, const double[::1] p, const double[::1] inp, double[:, ::1] pos,
                    double[:, ::1] R, double[:, ::1] vel, double[:, ::1] acc):
        cdef int n = self.real.nq, nb = self.real.nb
        _length("q", q.shape[0], n)
        _length("u", u.shape[0], n)
        _length("qdd", qdd.shape[0], n)
        _length("p", p.shape[0], self.n_p)
        _length("inputs", inp.shape[0], self.n_in)
        _shape("pos", pos.shape[0], pos.shape[1], nb, 3)
        _shape("R", R.shape[0], R.shape[1], nb, 9)
        _shape("vel", vel.shape[0], vel.shape[1], nb, 6)
        _shape("acc", acc.shape[0], acc.shape[1], nb, 6)
        self.real.body_states(&q[0], &u[0], &qdd[0], t, &p[0], &inp[0],
                              <double (*)[3]>&pos[0, 0], <double (*)[9]>&R[0, 0],
                              <double (*)[6]>&vel[0, 0], <double (*)[6]>&acc[0, 0])

    def body_states_trajectory(self, const double[::1] t, const double[:, ::1] q,
                               const double[:, ::1] u, const double[:, ::1] qdd,
                               const double[::1] p, const double[:, ::1] inp,
                               double[:, :, ::1] pos, double[:, :, ::1] R,
                               double[:, :, ::1] vel, double[:, :, ::1] acc):
        """body_states at every sample k of a trajectory (rows of q, u, qdd, inp), in one C
        loop."""
        cdef Py_ssize_t k, m = t.shape[0]
        cdef int n = self.real.nq, nb = self.real.nb
        _shape("q", q.shape[0], q.shape[1], m, n)
        _shape("u", u.shape[0], u.shape[1], m, n)
        _shape("qdd", qdd.shape[0], qdd.shape[1], m, n)
        _length("p", p.shape[0], self.n_p)
        _shape("inputs", inp.shape[0], inp.shape[1], m, self.n_in)
        for name, arr, width in (("pos", pos, 3), ("R", R, 9), ("vel", vel, 6), ("acc", acc, 6)):
            if arr.shape[0] != m or arr.shape[1] != nb or arr.shape[2] != width:
                raise ValueError(f"{name} needs shape ({m}, {nb}, {width}), got {arr.shape}")
        if m == 0:
            return
        with nogil:
            for k in range(m):
                self.real.body_states(&q[k, 0], &u[k, 0], &qdd[k, 0], t[k], &p[0], &inp[k, 0],
                                      <double (*)[3]>&pos[k, 0, 0], <double (*)[9]>&R[k, 0, 0],
                                      <double (*)[6]>&vel[k, 0, 0], <double (*)[6]>&acc[k, 0, 0])

    def forcing_terms_trajectory(self, const double[::1] t, const double[:, ::1] q,
                                 const double[:, ::1] u, const double[::1] p,
                                 const double[:, ::1] inp, double[:, :, ::1] out):
        """forcing_terms at every sample k of a trajectory (rows of q, u and inp), in one C
        loop: out[k] is the (kinds x n) table of sample k."""
        cdef Py_ssize_t k, m = t.shape[0]
        cdef int n = self.real.nq
        _shape("q", q.shape[0], q.shape[1], m, n)
        _shape("u", u.shape[0], u.shape[1], m, n)
        _length("p", p.shape[0], self.n_p)
        _shape("inputs", inp.shape[0], inp.shape[1], m, self.n_in)
        if out.shape[0] != m or out.shape[1] != self.real.nkind or out.shape[2] != n:
            raise ValueError(f"terms need shape ({m}, {self.real.nkind}, {n}), got {out.shape}")
        if m == 0:
            return
        with nogil:
            for k in range(m):
                self.real.forcing_terms(&q[k, 0], &u[k, 0], t[k], &p[0], &inp[k, 0],
                                        &out[k, 0, 0])

    def joint_laws_trajectory(self, const double[:, ::1] q, const double[:, ::1] u,
                              const double[::1] p, double[:, ::1] out):
        """The joint laws a small-motion model keeps nonlinear (friction, cubic springs,
        quadratic dampers, backlash, bilinear springs, generalized forces; N or N m, see
        kg_joint_laws.h) at every row of q, u, in one C loop: out (rows x n)."""
        cdef Py_ssize_t k, m = q.shape[0]
        cdef int n = self.real.nq
        _shape("q", q.shape[0], q.shape[1], m, n)
        _shape("u", u.shape[0], u.shape[1], m, n)
        _length("p", p.shape[0], self.n_p)
        _shape("laws", out.shape[0], out.shape[1], m, n)
        if m == 0:
            return
        with nogil:
            for k in range(m):
                self.real.joint_laws(&q[k, 0], &u[k, 0], &p[0], &out[k, 0])

    def rhs_trajectory(self, const double[::1] t, const double[:, ::1] x, const double[::1] p,
                       const double[:, ::1] inp, double[:, ::1] out):
        """rhs at every sample k of a trajectory (rows of x and inp), in one C loop."""
        cdef Py_ssize_t k, m = t.shape[0]
        cdef int n2 = 2 * self.real.nq
        _shape("x", x.shape[0], x.shape[1], m, n2)
        _length("p", p.shape[0], self.n_p)
        _shape("inputs", inp.shape[0], inp.shape[1], m, self.n_in)
        _shape("dx", out.shape[0], out.shape[1], m, n2)
        if m == 0:
            return
        with nogil:
            for k in range(m):
                self.real.rhs(t[k], &x[k, 0], &p[0], &inp[k, 0], &out[k, 0])

    def forcing_cs(self, const double complex[::1] q, const double complex[::1] u, double t,
                   const double[::1] p, const double complex[::1] inp,
                   double complex[::1] out):
        cdef int n = self.real.nq
        self._complex()
        _length("q", q.shape[0], n)
        _length("u", u.shape[0], n)
        _length("p", p.shape[0], self.n_p)
        _length("inputs", inp.shape[0], self.n_in)
        _length("F", out.shape[0], n)
        self.cplx.forcing(<const double *>&q[0], <const double *>&u[0], t, &p[0],
                          <const double *>&inp[0], <double *>&out[0])

    def rhs_cs(self, double t, const double complex[::1] x, const double[::1] p,
               const double complex[::1] inp, double complex[::1] out):
        cdef int n2 = 2 * self.real.nq
        self._complex()
        _length("x", x.shape[0], n2)
        _length("p", p.shape[0], self.n_p)
        _length("inputs", inp.shape[0], self.n_in)
        _length("dx", out.shape[0], n2)
        self.cplx.rhs(t, <const double *>&x[0], &p[0], <const double *>&inp[0],
                      <double *>&out[0])

    def mass_matrix_cs(self, const double complex[::1] q, const double[::1] p, double t,
                       double complex[:, ::1] out):
        cdef int n = self.real.nq
        self._complex()
        _length("q", q.shape[0], n)
        _length("p", p.shape[0], self.n_p)
        _shape("M", out.shape[0], out.shape[1], n, n)
        self.cplx.mass_matrix(<const double *>&q[0], &p[0], t, <double *>&out[0, 0])

    def rhs_jacobian(self, double t, const double[::1] x, const double[::1] p,
                     const double[::1] inp, double[:, ::1] out):
        """d(rhs)/dx (2n x 2n), exact (complex step in C)."""
        cdef int n2 = 2 * self.real.nq
        self._complex()
        _length("x", x.shape[0], n2)
        _length("p", p.shape[0], self.n_p)
        _length("inputs", inp.shape[0], self.n_in)
        _shape("jacobian", out.shape[0], out.shape[1], n2, n2)
        self.cplx.rhs_jacobian(t, &x[0], &p[0], &inp[0], &out[0, 0])

    def linear_matrices(self, const double[::1] q0, double t, const double[::1] p,
                        double[:, ::1] K, double[:, ::1] C, double[:, ::1] B):
        """K = -dF/dq, C = -dF/du, B = dF/dw about (q0, u = 0); B has max(inputs, 1)
        columns."""
        cdef int n = self.real.nq
        self._complex()
        _length("q0", q0.shape[0], n)
        _length("p", p.shape[0], self.n_p)
        _shape("K", K.shape[0], K.shape[1], n, n)
        _shape("C", C.shape[0], C.shape[1], n, n)
        _shape("B", B.shape[0], B.shape[1], n, self.n_in)
        self.cplx.linear_matrices(&q0[0], t, &p[0], &K[0, 0], &C[0, 0], &B[0, 0])

    def joint_law_slopes(self, const double[::1] q0, const double[::1] p, double[::1] kd,
                         double[::1] cd):
        """First-order terms of the joint laws a small-motion model keeps nonlinear about
        (q0, u = 0), per coordinate: kd = dF_laws/dq, cd = dF_laws/du, exact (complex step in
        C; at a kink the slope on the side of increasing q or u, as linear_matrices')."""
        cdef int n = self.real.nq
        self._complex()
        _length("q0", q0.shape[0], n)
        _length("p", p.shape[0], self.n_p)
        _length("kd", kd.shape[0], n)
        _length("cd", cd.shape[0], n)
        self.cplx.joint_law_slopes(&q0[0], &p[0], &kd[0], &cd[0])

    def integrate(self, const double[::1] grid, const double[::1] x0, const double[::1] p, w,
                  sampled, double rtol, double atol, double h0, int max_steps, double bound2,
                  double[:, ::1] out):
        """States at the times ``grid`` (s) from x0 by Dormand-Prince 5(4) in C; every step
        ends on the next grid time. w: None (inputs from the model's time laws) or
        (len(grid), N_INPUTS) samples, linear between grid times; sampled: None (every
        channel of w) or a 0/1 flag per channel (the others from the laws). Returns (status,
        time reached, rhs evaluations): status 0 ok, 1 max_steps exceeded in one interval
        (stiff), 2 step underflow, 3 diverged."""
        cdef const double[:, ::1] wv
        cdef const int[::1] mv
        cdef const double *wp = NULL
        cdef const int *mp = NULL
        cdef double t_fail = 0.0
        cdef long n_rhs = 0
        cdef int status
        cdef int n2 = 2 * self.real.nq
        _length("x0", x0.shape[0], n2)
        _length("p", p.shape[0], self.n_p)
        _shape("out", out.shape[0], out.shape[1], grid.shape[0], n2)
        if grid.shape[0] == 0:
            return 0, 0.0, 0
        if w is not None:
            wv = np.ascontiguousarray(w, dtype=np.float64).reshape(grid.shape[0], -1)
            if wv.shape[1] != self.n_in:
                raise ValueError(f"w needs {self.n_in} columns, got {wv.shape[1]}")
            wp = &wv[0, 0]
            if sampled is not None:
                mv = np.ascontiguousarray(sampled, dtype=np.intc)
                if mv.shape[0] != self.n_in:
                    raise ValueError(f"sampled needs {self.n_in} flags, got {mv.shape[0]}")
                mp = &mv[0]
        with nogil:
            status = self.real.integrate(&grid[0], <int>grid.shape[0], &x0[0], &p[0], wp, mp,
                                         rtol, atol, h0, max_steps, bound2, &out[0, 0],
                                         &t_fail, &n_rhs)
        return status, t_fail, n_rhs

    def integrate_laws(self, int substeps, const double[::1] x0, const double[::1] p,
                       const double[:, ::1] w, int n_w, const double[:, ::1] Phi,
                       const double[:, ::1] G0w, const double[:, ::1] G1w,
                       const int[::1] active, const double[:, ::1] G0g,
                       const double[:, ::1] G1g, const double[::1] q0, const double[::1] F0,
                       const double[::1] kd, const double[::1] cd, double tol, int max_iter,
                       double bound2, double[:, ::1] out):
        """The small-oscillation model with nonlinear joint laws on a uniform grid by the
        exponential integrator in C (see kg_integrate_laws): y = x - (q0, 0) in and out. w:
        (len(grid), N_INPUTS) samples, of which the first n_w are used (w, G0w, G1w have at
        least one column). Returns the status: 0 ok, 1 fixed point failed, 3 diverged."""
        cdef int status
        cdef int n = self.real.nq, n2 = 2 * self.real.nq
        cdef Py_ssize_t m = out.shape[0]
        _length("x0", x0.shape[0], n2)
        _length("p", p.shape[0], self.n_p)
        _shape("w", w.shape[0], w.shape[1], m, self.n_in)
        if n_w < 0 or n_w > self.n_in:
            raise ValueError(f"n_w must be in 0..{self.n_in}, got {n_w}")
        _shape("Phi", Phi.shape[0], Phi.shape[1], n2, n2)
        _shape("G0w", G0w.shape[0], G0w.shape[1], n2, max(n_w, 1))
        _shape("G1w", G1w.shape[0], G1w.shape[1], n2, max(n_w, 1))
        _shape("G0g", G0g.shape[0], G0g.shape[1], n2, max(active.shape[0], 1))
        _shape("G1g", G1g.shape[0], G1g.shape[1], n2, max(active.shape[0], 1))
        for k in range(active.shape[0]):
            if active[k] < 0 or active[k] >= n:
                raise ValueError(f"active coordinate {active[k]} is not in 0..{n - 1}")
        _length("q0", q0.shape[0], n)
        _length("F0", F0.shape[0], n)
        _length("kd", kd.shape[0], n)
        _length("cd", cd.shape[0], n)
        _shape("out", out.shape[0], out.shape[1], m, n2)
        if m == 0:
            return 0
        with nogil:
            status = self.real.integrate_laws(<int>m, substeps, &x0[0], &p[0], &w[0, 0], n_w,
                                              &Phi[0, 0], &G0w[0, 0], &G1w[0, 0],
                                              <int>active.shape[0], &active[0], &G0g[0, 0],
                                              &G1g[0, 0], &q0[0], &F0[0], &kd[0], &cd[0], tol,
                                              max_iter, bound2, &out[0, 0])
        return status

    def energy(self, const double[::1] q, const double[::1] u, double t, const double[::1] p,
               double[::1] out):
        """out = (kinetic, gravity potential, spring potential) in J, relative to the base."""
        cdef int n = self.real.nq
        _length("q", q.shape[0], n)
        _length("u", u.shape[0], n)
        _length("p", p.shape[0], self.n_p)
        _length("energy", out.shape[0], 3)
        self.real.energy(&q[0], &u[0], t, &p[0], &out[0])

    def rest_position(self, const double[::1] p, double[::1] out):
        """Coordinates at the joint springs' rest values (m or rad)."""
        _length("p", p.shape[0], self.n_p)
        _length("q", out.shape[0], self.real.nq)
        self.real.rest_position(&p[0], &out[0])

    def breakpoints(self, const double[::1] p):
        """Sorted times (s) where an input law is discontinuous (pulse edges, sweep ends,
        tables)."""
        _length("p", p.shape[0], self.n_p)
        out = np.empty(max(self.real.nbreak, 1))
        cdef double[::1] ov = out
        cdef int n = self.real.breakpoints(&p[0], &ov[0])
        return np.unique(out[:n])
