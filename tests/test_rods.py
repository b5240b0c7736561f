"""Elastic rods (seed 001): Galerkin rods with prescribed rotation against closed forms, an
independent Galerkin eigen-solution, the seed's own flexibility formula, the Pasek coupling and
the angular-momentum theorem."""
import numpy as np
import pytest

from kanegen.analysis import flexibility as fx
from kanegen.errors import InputError, ModelError
from kanegen.model import Model, model_from_dict, to_toml

E, RHO, AREA = 3.0e9, 1200.0, 1.0e-4
A_WAVE = np.sqrt(E / RHO)                      # 1581 m/s
EFFECTS = ["centrifugal", "coriolis", "viscous_damping"]


def rod_model(name, modes, fields="axial", shape="seed", base="attached", offset=0.0, spin=0.0,
              beta=0.0, length=1.0, effects=EFFECTS, rotation=None):
    m = Model(name, parameters={"Ey": E, "rho": RHO, "A": AREA, "W": spin, "beta": beta,
                                "L": length, "s": offset}, effects=list(effects))
    m.add_rod("rod", length="L", density="rho", area="A", young="Ey", damping="beta",
              modes=modes, fields=fields, shape=shape, base=base, offset="s",
              rotation=rotation or {"type": "constant_rate", "rate": "W"})
    return m


def chain_model(name, modes, fields="axial", shape="seed", spin=0.0, beta=0.0, rate2="zero"):
    m = Model(name, parameters={"Ey": E, "rho": RHO, "A": AREA, "W": spin, "beta": beta,
                                "l1": 1.0, "l2": 0.8, "zero": 0.0}, effects=EFFECTS)
    for k, parent, rate in ((1, "ground", "W"), (2, "rod1", rate2)):
        m.add_rod(f"rod{k}", parent=parent, length=f"l{k}", density="rho", area="A",
                  young="Ey", damping="beta", modes=modes, fields=fields, shape=shape,
                  rotation={"type": "constant_rate", "rate": rate})
    return m


def _partial_specs(tag, modes, fields, shape, spin, beta):
    free_shape = "polynomial" if shape == "polynomial" else "cosine"
    return {f"{tag}_r1": lambda: rod_model(f"{tag}_r1", modes, fields, shape=shape, spin=spin,
                                           beta=beta),
            f"{tag}_r2": lambda: rod_model(f"{tag}_r2", modes, fields, shape=free_shape,
                                           base="free", offset=1.0, spin=spin, beta=beta,
                                           length=0.8),
            f"{tag}_ch": lambda: chain_model(f"{tag}_ch", modes, fields, shape=shape, spin=spin,
                                             beta=beta)}


# every model the tests compile, built two at a time up front (the compiler is most of the time)
SPECS = {
    "ff6": lambda: rod_model("ff6", 6),
    "ff24": lambda: rod_model("ff24", 24),
    "ffpoly": lambda: rod_model("ffpoly", 8, shape="polynomial"),
    "cf_sine": lambda: rod_model("cf_sine", 5, spin=300.0, effects=["centrifugal"]),
    "cf_poly": lambda: rod_model("cf_poly", 8, shape="polynomial", spin=300.0,
                                 effects=["centrifugal"]),
    "cf_off": lambda: rod_model("cf_off", 5, spin=300.0, effects=[]),
    "ip_split": lambda: rod_model("ip_split", 3, fields="in_plane", spin=400.0,
                                  effects=["centrifugal", "coriolis"]),
    "eq37_sine": lambda: rod_model("eq37_sine", 6, fields="in_plane", shape="seed",
                                   base="attached", spin=300.0, beta=50.0),
    "eq37_cosine_free": lambda: rod_model("eq37_cosine_free", 6, fields="in_plane",
                                          shape="cosine", base="free", spin=300.0, beta=50.0),
    **_partial_specs("pk", 8, "axial", "polynomial", 0.0, 0.0),
    **_partial_specs("pkip", 6, "in_plane", "polynomial", 300.0, 40.0),
    "seedch4": lambda: chain_model("seedch4", 4),
    "seedch12": lambda: chain_model("seedch12", 12),
    "spin": lambda: rod_model("spin", 3, fields="in_plane", spin=200.0,
                              effects=["large_motion", "centrifugal", "coriolis"],
                              rotation={"type": "spin_up", "rate": "W", "duration": 0.02}),
    "relrot": lambda: chain_model("relrot", 2, spin=50.0, rate2="W"),
}


@pytest.fixture(scope="module")
def models(tmp_path_factory):
    """Derive and generate one after the other (SymPy is not thread-safe), compile two at a
    time (the compiler runs in a subprocess)."""
    from concurrent.futures import ThreadPoolExecutor

    from kanegen.build import build_folder
    from kanegen.codegen import generate
    from kanegen.loader import compiled_from_folder
    from kanegen.model import read_model
    out = tmp_path_factory.mktemp("rod_models")
    folders = {}
    for key, spec in SPECS.items():
        path = out / f"{key}.toml"
        path.write_text(to_toml(spec().to_dict()))
        folders[key] = generate(read_model(path), out / "generated")
    jobs = [(folder, part) for folder in folders.values() for part in ("real", "complex")]
    with ThreadPoolExecutor(2) as pool:
        list(pool.map(lambda job: build_folder(*job), jobs))
    return {key: compiled_from_folder(folders[key]) for key in SPECS}


F = np.linspace(20.0, 1500.0, 60)


@pytest.mark.slow   # the rods study: 20 rod models compiled up front
def test_fixed_free_rod_frequencies_static_limit_and_tip_receptance(models):
    errors = {}
    for n in (6, 24):
        model = models[f"ff{n}"]
        lin = model.linearize()
        f, _ = lin.undamped_modes()
        exact = A_WAVE * (2 * np.arange(n) + 1) / 4.0           # a (2n+1) pi / (2 l), in Hz
        assert np.allclose(f, exact, rtol=1e-10)
        # static limit: the modal sum of the sine family, sum 8/(pi^2 (2i+1)^2) -> 1, times l/(EA)
        y0 = fx.receptance(model, [1e-6], ("rod", 1.0), ("rod", 1.0)).response[0]
        partial = np.sum(8 / (np.pi ** 2 * (2 * np.arange(n) + 1) ** 2))
        assert y0.real == pytest.approx(partial * 1.0 / (E * AREA), rel=1e-9)
        Y = fx.receptance(model, F, ("rod", 1.0), ("rod", 1.0)).response
        ex = fx.fixed_free_receptance(F, E, AREA, RHO, 1.0)
        errors[n] = np.median(np.abs(Y - ex) / np.abs(ex))
    # tends to tan(Omega l / a) / (E A Omega / a) as modes are added (1/N at the load point)
    assert errors[24] < errors[6] / 3 and errors[24] < 0.03
    # a family with the right end slope converges spectrally
    poly = models["ffpoly"]
    Y = fx.receptance(poly, F, ("rod", 1.0), ("rod", 1.0)).response
    ex = fx.fixed_free_receptance(F, E, AREA, RHO, 1.0)
    assert np.median(np.abs(Y - ex) / np.abs(ex)) < 1e-6


@pytest.mark.slow   # the rods study: 20 rod models compiled up front
def test_centrifugal_softening_of_the_longitudinal_field(models):
    spin = 300.0
    sine = models["cf_sine"]
    f, _ = sine.linearize().undamped_modes()
    kappa = (2 * np.arange(5) + 1) * np.pi / 2.0
    assert np.allclose(2 * np.pi * f, np.sqrt((A_WAVE * kappa) ** 2 - spin ** 2), rtol=1e-10)
    # the continuum with the centrifugal term: k^2 = (Omega^2 + W^2) / a^2
    poly = models["cf_poly"]
    Y = fx.receptance(poly, F, ("rod", 1.0), ("rod", 1.0)).response
    ex = fx.fixed_free_receptance(F, E, AREA, RHO, 1.0, spin=spin)
    assert np.median(np.abs(Y - ex) / np.abs(ex)) < 1e-6
    # switching the effect off restores the non-rotating frequencies
    off = models["cf_off"]
    f0, _ = off.linearize().undamped_modes()
    assert np.allclose(2 * np.pi * f0, A_WAVE * kappa, rtol=1e-10)


@pytest.mark.slow   # the rods study: 20 rod models compiled up front
def test_coriolis_splits_each_mode_in_plane(models):
    spin, n = 400.0, 3
    model = models["ip_split"]
    lin = model.linearize()
    A, _ = lin.state_matrices()
    lam = np.linalg.eigvals(A)
    got = np.sort(lam.imag[lam.imag > 0])
    # independent Galerkin system of the seed's Eqs. 17-18 with sin modes (orthogonal, int = l/2):
    # X'' - 2W Y' + (a^2 k^2 - W^2) X = 0,  Y'' + 2W X' + (a^2 k^2 - W^2) Y = 0
    kappa = (2 * np.arange(n) + 1) * np.pi / 2.0
    Kd = np.diag((A_WAVE * kappa) ** 2 - spin ** 2)
    Z, I = np.zeros((n, n)), np.eye(n)
    G = np.block([[Z, -2 * spin * I], [2 * spin * I, Z]])
    S = np.block([[np.zeros((2 * n, 2 * n)), np.eye(2 * n)],
                  [-np.block([[Kd, Z], [Z, Kd]]), -G]])
    mu = np.linalg.eigvals(S)
    assert np.allclose(got, np.sort(mu.imag[mu.imag > 0]), rtol=1e-10)
    # closed form: each longitudinal frequency a kappa splits into a kappa -/+ W
    assert np.allclose(got, np.sort(np.r_[A_WAVE * kappa - spin, A_WAVE * kappa + spin]),
                       rtol=1e-10)


@pytest.mark.parametrize("shape,base,family", [("seed", "attached", "sine"),
                                               ("cosine", "free", "cosine_free")])
@pytest.mark.slow   # the rods study: 20 rod models compiled up front
def test_seed_partial_flexibility_formula(models, shape, base, family):
    spin, beta = 300.0, 50.0
    model = models[f"eq37_{family}"]
    Y = fx.receptance(model, F, ("rod", 0.7), ("rod", 1.0)).response
    Ys = fx.seed_partial_flexibility(F, 0.7, 1.0, 1.0, E, AREA, RHO, spin=spin, beta=beta,
                                     modes=6, family=family)
    assert np.max(np.abs(Y - Ys) / np.abs(Ys)) < 1e-10


def test_pasek_formula_is_receptance_coupling_and_exact_for_closed_forms():
    rng = np.random.default_rng(3)
    Y = rng.normal(size=(5, 7)) + 1j * rng.normal(size=(5, 7))
    assert np.allclose(fx.pasek_substitute(*Y), fx.substitute_flexibility(*Y), rtol=1e-12)
    ya, yb, yc, yd = fx.free_free_receptances(F, E, AREA, RHO, 0.8)
    yb1 = fx.fixed_free_receptance(F, E, AREA, RHO, 1.0)
    assert np.allclose(fx.pasek_substitute(ya, yb, yc, yd, yb1),
                       fx.fixed_free_receptance(F, E, AREA, RHO, 1.8), rtol=1e-9)


def _Y(model, rr, xr, rf, xf, ar="axial", af="axial"):
    return fx.receptance(model, F, (rr, xr), (rf, xf), ar, af).response


@pytest.mark.slow   # the rods study: 20 rod models compiled up front
def test_pasek_substitute_flexibility_equals_the_assembled_chain(models):
    rod1, rod2, chain = models["pk_r1"], models["pk_r2"], models["pk_ch"]
    Yz = fx.pasek_substitute(_Y(rod2, "rod", 0, "rod", 0), _Y(rod2, "rod", 0.8, "rod", 0.8),
                             _Y(rod2, "rod", 0, "rod", 0.8), _Y(rod2, "rod", 0.8, "rod", 0),
                             _Y(rod1, "rod", 1.0, "rod", 1.0))
    Ych = _Y(chain, "rod2", 0.8, "rod2", 0.8)
    exact = fx.fixed_free_receptance(F, E, AREA, RHO, 1.8)
    assert np.median(np.abs(Yz - Ych) / np.abs(Ych)) < 1e-5
    assert np.median(np.abs(Ych - exact) / np.abs(exact)) < 1e-6


@pytest.mark.slow   # the rods study: 20 rod models compiled up front
def test_pasek_in_plane_rotating_damped_as_2x2_receptance_coupling(models):
    rod1, rod2, chain = models["pkip_r1"], models["pkip_r2"], models["pkip_ch"]

    lins = {id(m): m.linearize() for m in (rod1, rod2, chain)}

    def mat(model, rr, xr, rf, xf):
        Y = fx.receptance_matrix(model, F, (rr, xr), (rf, xf), lin=lins[id(model)])
        assert np.allclose(Y[:, 1, 0], _Y(model, rr, xr, rf, xf, "transverse", "axial"),
                           rtol=1e-12) if model is rod1 else True
        return Y
    Yz = fx.substitute_flexibility(mat(rod2, "rod", 0, "rod", 0), mat(rod2, "rod", 0.8, "rod", 0.8),
                                   mat(rod2, "rod", 0, "rod", 0.8), mat(rod2, "rod", 0.8, "rod", 0),
                                   mat(rod1, "rod", 1.0, "rod", 1.0))
    Ych = mat(chain, "rod2", 0.8, "rod2", 0.8)
    assert np.median(np.abs(Yz - Ych) / np.abs(Ych)) < 1e-4


@pytest.mark.slow   # the rods study: 20 rod models compiled up front
def test_seed_families_converge_in_the_chain(models):
    """The seed's families have zero strain at the junction (sin' = 0 at the tip of rod 1,
    cos' = 0 at the base of rod 2), so the chain converges only algebraically -- checked and
    documented, with the polynomial family as the accurate alternative."""
    exact = fx.fixed_free_receptance(F, E, AREA, RHO, 1.8)
    err = []
    for n in (4, 12):
        ch = models[f"seedch{n}"]
        Y = _Y(ch, "rod2", 0.8, "rod2", 0.8)
        err.append(np.median(np.abs(Y - exact) / np.abs(exact)))
        f, _ = ch.linearize().undamped_modes()
        assert f[0] == pytest.approx(A_WAVE / (4 * 1.8), rel={4: 0.03, 12: 0.01}[n])
    assert err[1] < err[0] / 2


@pytest.mark.slow   # the rods study: 20 rod models compiled up front
def test_spin_up_energy_balance_with_the_drive_torque(models):
    """Spin-up from rest with the large-motion terms: the change of kinetic + strain energy
    (kernels) equals the drive work int W dH_z, H_z the angular momentum about the hub computed
    here by quadrature over the sections' positions and velocities."""
    import kanegen
    model = models["spin"]
    t = np.linspace(0.0, 0.03, 1201)
    sol = kanegen.simulate(model, (0.0, 0.03), t_eval=t, rtol=1e-11, atol=1e-14)
    xg, wg = np.polynomial.legendre.leggauss(24)
    xs, ws = 0.5 * (xg + 1.0), 0.5 * wg                   # sections on a 1 m rod
    rows = np.array([model.section_shapes("rod", x) for x in xs])   # (24, 2, n)
    H, energy, W = np.empty(len(t)), np.empty(len(t)), np.empty(len(t))
    for i, ti in enumerate(t):
        q, u = sol.q[i], sol.u[i]
        st = model.body_states(q, u, t=ti)
        R, w = st["rotation"][0][:2, :2], st["angular_velocity"][0][2]
        local = np.stack([xs + rows[:, 0] @ q, rows[:, 1] @ q])       # rod axes, m
        local_v = np.stack([rows[:, 0] @ u, rows[:, 1] @ u])
        r = R @ local
        v = R @ local_v + w * np.stack([-r[1], r[0]])                 # + omega x r
        H[i] = RHO * AREA * np.sum(ws * (r[0] * v[1] - r[1] * v[0]))
        e = model.energy(q, u, t=ti)
        energy[i] = e["kinetic"] + e["spring"]
        W[i] = w
    work = np.concatenate([[0.0], np.cumsum(0.5 * (W[1:] + W[:-1]) * np.diff(H))])
    assert energy[-1] > 100.0                               # J: the spin-up did real work
    assert np.max(np.abs(energy - energy[0] - work)) < 1e-5 * energy[-1]


@pytest.mark.slow   # the rods study: 20 rod models compiled up front
def test_relative_rotation_has_no_receptance(models):
    compiled = models["relrot"]
    with pytest.raises(InputError, match="periodic"):
        fx.receptance(compiled, F, ("rod2", 0.8), ("rod2", 0.8))


def test_rod_model_errors_name_the_rod_and_key():
    base = {"name": "bad", "parameters": {"L": 1.0}}

    def rod(**kw):
        spec = {"name": "r", "length": "L", "density": 1000, "area": 1e-4, "young": 1e9}
        spec.update(kw)
        return spec
    with pytest.raises(ModelError, match="'r'.*density"):
        spec = rod()
        del spec["density"]
        model_from_dict({**base, "rod": [spec]})
    with pytest.raises(ModelError, match="free base"):
        model_from_dict({**base, "rod": [rod(), rod(name="s", parent="r", base="free")]})
    with pytest.raises(ModelError, match="sine family"):
        model_from_dict({**base, "rod": [rod(base="free", shape="sine")]})
    with pytest.raises(ModelError, match="section"):
        model_from_dict({**base, "rod": [rod()], "load": [
            {"name": "F", "body": "r", "point": [2.0, 0, 0], "direction": "x",
             "law": {"type": "constant", "value": 1}}]})
    with pytest.raises(ModelError, match="Hilbert"):
        model_from_dict({**base, "rod": [rod(shape="polynomial", modes=14)]})
    with pytest.raises(ModelError, match="either rigid"):
        model_from_dict({**base, "rod": [rod()], "body": [{"name": "b", "parent": "ground",
                                                            "mass": 1}]})


def test_large_rod_headers_ask_for_O1(monkeypatch, repo):
    """Straight-line kernels of 10^4 statements cost GCC minutes at -O2; the generated header
    then asks for -O1 itself (bundled models are below the threshold)."""
    from kanegen import codegen
    from kanegen.codegen import rods as rod_emitter
    from kanegen.derive import derive
    from kanegen.model import read_model
    model = read_model(repo / "kanegen" / "models" / "rod_chain2.toml")
    name = "rod_chain2_model.h"
    assert "#pragma GCC optimize" not in codegen.render(derive(model))[name]
    monkeypatch.setattr(rod_emitter, "LARGE_EXPLICIT_HEADER", 1000)
    assert '#pragma GCC optimize ("O1")' in codegen.render(derive(model))[name]
