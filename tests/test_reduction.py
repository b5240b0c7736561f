"""Model reduction (issue 6): continued fractions with frequency matching (seed 000, second
note) against balanced and modal truncation.

Truth independent of the reduction code: a continued fraction assembled from chosen
coefficients (the Routh array must give them back exactly), the uniform spring-mass chain whose
Cauer form about infinity in lambda = s^2 is the chain itself (m, 1/k, m, 1/k, ...), the
moments / Markov parameters / frequency response of the full model computed from its matrices,
and the balanced-truncation bound. One compiled model (the shared 5-mass chain with ground
motion, conftest's ``chain``), used undamped and damped through its parameters.
"""
import argparse
import json
import warnings
from fractions import Fraction

import numpy as np
import pytest
from conftest import BAND, K_VAL, M_VAL, N_MASS, TIP_IN, TIP_OUT

from kanegen.analysis.reduction import (
    ReductionError,
    TransferFunction,
    back_substitute,
    balanced_truncation,
    cauer_routh,
    cauer_series,
    frequency_error,
    gain_margin,
    modal_truncation,
    reduce_cf,
    reduce_cf_search,
    robustness,
    series_quotient,
    transfer_function,
)


@pytest.fixture(scope="module")
def tip(chain):
    return transfer_function(chain, TIP_IN, TIP_OUT)


# ----------------------------------------------------------------------------------------
# the Routh array and its series form against a continued fraction of known coefficients
# ----------------------------------------------------------------------------------------
H_KNOWN = [Fraction(3, 2), Fraction(-2, 7), Fraction(5, 3), Fraction(4, 9)]
E_KNOWN = [Fraction(2, 5), Fraction(7, 4), Fraction(-1, 3), Fraction(6, 5)]
REM = ([Fraction(1), Fraction(1, 2)], [Fraction(3), Fraction(2), Fraction(5, 4)])  # F_N, F_D


def test_routh_array_recovers_a_known_continued_fraction():
    """G = [h1 + [h2/s + [h3 + [h4/s + [E1 s + [E2 + [E3 s + [E4 + F]^-1 ..."""
    num, den = back_substitute(H_KNOWN, E_KNOWN, *REM)
    assert len(den) - 1 == 4 + 2 and len(num) < len(den)      # n = (i + j)/2 + deg F_D
    h, E, FN, FD = cauer_routh(num, den, 4, 4)
    assert h == H_KNOWN and E == E_KNOWN                      # exact (Fraction) equality
    # the remainder rows are F_N, F_D up to a common factor
    ratio = FD[0] / REM[1][0]
    assert [x / ratio for x in FD] == REM[1] and [x / ratio for x in FN] == REM[0]
    with pytest.raises(ReductionError, match="exhausted|breaks down"):
        cauer_routh(num, den, 4, 10)


def test_series_route_gives_the_routh_coefficients():
    num, den = back_substitute(H_KNOWN, E_KNOWN, *REM)
    taylor = series_quotient(num, den, 4)
    # about infinity: G(1/z) = z^(deg den - deg num) rev(num)(z) / rev(den)(z)
    shift = len(den) - len(num)
    laurent = [Fraction(0)] * shift + series_quotient(num[::-1], den[::-1], 12)
    h, E = cauer_series(taylor, laurent, 4, 4)
    assert h == H_KNOWN and E == E_KNOWN


def test_uniform_chain_cauer_form_is_the_chain(chain):
    """Undamped uniform chain, tip force to tip displacement: in lambda = s^2 the receptance
    is 1/(m lambda + 1/(1/k + 1/(m lambda + ... + 1/(1/k)))) - the expansion about infinity
    gives the masses and compliances back, 2n terms, nothing left."""
    tf = transfer_function(chain, TIP_IN, TIP_OUT, p={"c": 0.0})
    rat = tf.rational(exact=True)
    assert rat.exact and rat.rel_error < 1e-8
    num, den = rat.num_exact, rat.den_exact
    assert all(x == 0 for x in num[1::2]) and all(x == 0 for x in den[1::2])
    h, E, FN, FD = cauer_routh(num[::2], den[::2], 0, 2 * N_MASS)
    expect = [M_VAL, 1 / K_VAL] * N_MASS
    np.testing.assert_allclose([float(e) for e in E], expect, rtol=1e-12)
    assert all(x == 0 for x in FN)
    # and the static compliance n/k
    assert float(den[0] / num[0]) == pytest.approx(K_VAL / N_MASS, rel=1e-12)


# ----------------------------------------------------------------------------------------
# the seed's reduction on the damped chain
# ----------------------------------------------------------------------------------------
@pytest.mark.filterwarnings("ignore::UserWarning")
@pytest.mark.parametrize("order, i, j, match", [
    (4, 2, 2, None),            # m = 2 at the two highest resonance peaks
    (3, 2, 2, [2.0]),
    (4, 4, 0, [1.0, 3.0]),
    (6, 4, 2, [0.8, 2.5, 6.0]),
    (3, 2, 0, [1.2, 4.0]),
])
def test_cf_reproduces_moments_markov_parameters_and_matched_values(tip, order, i, j, match):
    R = reduce_cf(tip, order, i=i, j=j, match_hz=match, freqs_hz=BAND, route="routh")
    Rs = reduce_cf(tip, order, i=i, j=j, match_hz=match, freqs_hz=BAND, route="series")
    m = R.info["m"]
    assert order == (i + j) // 2 + m and len(R.den_p) - 1 == order
    assert len(R.num_p) <= order                              # r - 1 zeros at most
    assert R.info["form"] == "seed"
    # both routes: the same continued fraction and the same R
    np.testing.assert_allclose(R.info["h"], Rs.info["h"], rtol=1e-9)
    np.testing.assert_allclose(R.info["E"], Rs.info["E"], rtol=1e-9)
    gR, gS = R.frequency_response(BAND), Rs.frequency_response(BAND)
    np.testing.assert_allclose(gS, gR, rtol=1e-7, atol=1e-9 * np.abs(gR).max())
    sc = R.scale
    tG, tR = tip.taylor(i + 1, sc), R.taylor(i + 1, sc)
    np.testing.assert_allclose(tR[:i], tG[:i], rtol=1e-8)    # i time moments
    if i:
        assert abs(tR[i] - tG[i]) > 1e-6 * abs(tG[i])      # and not one more (generic)
    mG, mR = tip.markov(max(j + 1, 3), sc), R.markov(max(j + 1, 3), sc)
    np.testing.assert_allclose(mR[:j + 1], mG[:j + 1], rtol=1e-8, atol=1e-12 * np.abs(mG).max())
    assert mG[1] == 0 and mG[2] != 0                        # receptance: relative degree 2
    for f in R.info["match_hz"]:
        g, r = tip(2j * np.pi * f), R(2j * np.pi * f)
        assert abs(r) == pytest.approx(abs(g), rel=1e-9)
        assert np.angle(r / g) == pytest.approx(0.0, abs=1e-9)


def test_default_matching_points_are_the_peaks(tip):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        R = reduce_cf(tip, 4, freqs_hz=BAND)
    assert (R.info["i"], R.info["j"], R.info["m"]) == (2, 2, 2)
    f1 = np.sqrt(K_VAL / M_VAL) * 2 * np.sin(np.pi / (2 * (2 * N_MASS + 1))) / (2 * np.pi)
    assert R.info["match_kinds"] == ["peak", "peak"]
    assert min(R.info["match_hz"]) == pytest.approx(f1, rel=0.01)   # lightly damped mode 1


@pytest.mark.filterwarnings("ignore::UserWarning")
def test_transmissibility_outside_the_seed_form(chain):
    """Seat acceleration to absolute tip acceleration: G = 1 + s^2 c X b (t_1 = 0, so the
    seed's h_2 does not exist): reduced as G(0) + s^2 G'; R keeps G(0) = 1 and G(inf) = 0."""
    tf = transfer_function(chain, "ground_acceleration", "m5.acceleration.x")
    assert tf.D == 0 and tf.relative_degree() == N_MASS
    tG = tf.taylor(6)
    assert tG[0] == pytest.approx(1.0, rel=1e-12) and tG[1] == 0
    for route in ("routh", "series"):
        R = reduce_cf(tf, 4, i=2, j=2, match_hz=[1.1, 3.2], freqs_hz=BAND, route=route)
        assert R.info["form"] == "G(0) + s^2 G'"
        assert R(0.0).real == pytest.approx(1.0, rel=1e-12)
        assert len(R.num_p) <= len(R.den_p) - 1                  # strictly proper
        sc = R.scale
        np.testing.assert_allclose(R.taylor(4, sc), tf.taylor(4, sc), rtol=1e-8, atol=1e-14)
        for f in (1.1, 3.2):
            assert R(2j * np.pi * f) == pytest.approx(tf(2j * np.pi * f), rel=1e-9)
    with pytest.raises(ReductionError, match="raise j"):
        reduce_cf(tf, 4, i=6, j=0, match_hz=[1.1], freqs_hz=BAND)


def test_search_gives_a_stable_model_with_the_gain_margin(chain):
    """The seed's point: matching at the phase crossover keeps the gain margin of a loop."""
    tf = transfer_function(chain, "ground_acceleration", "m5.acceleration.x")
    R = reduce_cf_search(tf, 4, BAND)
    assert R.stable and R.info["search"]["stable"] >= 1
    assert "phase crossover" in R.info["match_kinds"]
    grid = np.geomspace(0.2, 120.0, 800)
    gm, fpc = gain_margin(tf, grid)
    gm_r, fpc_r = gain_margin(R, grid)
    assert np.isfinite(gm) and gm_r == pytest.approx(gm, rel=1e-8)
    assert fpc_r == pytest.approx(fpc, rel=1e-8)
    bt = balanced_truncation(tf, 4)
    assert frequency_error(tf, R, BAND)["rel_to_peak"] < 10 * max(
        frequency_error(tf, bt, BAND)["rel_to_peak"], 1e-3)


# ----------------------------------------------------------------------------------------
# balanced and modal truncation
# ----------------------------------------------------------------------------------------
def test_balanced_truncation_error_bound(tip):
    f = np.concatenate([np.geomspace(0.01, 100, 2000), BAND])
    g = tip.frequency_response(f)
    hsv = None
    for r in range(1, 8):
        R = balanced_truncation(tip, r)
        hsv = np.array(R.info["hsv"])
        err = np.abs(g - R.frequency_response(f)).max()
        assert R.stable
        assert err <= R.info["bound"] * (1 + 1e-9)
        assert R.info["bound"] == pytest.approx(2 * hsv[r:].sum())
        assert err >= 0.5 * hsv[r]                             # ||G - R|| >= sigma_{r+1}
    assert np.all(np.diff(hsv) <= 0) and len(hsv) == tip.n_states


def test_modal_truncation(tip):
    lam = tip.poles()
    R = modal_truncation(tip, 4, select="lowest")
    low = lam[np.argsort(np.abs(lam))][:4]
    np.testing.assert_allclose(np.sort_complex(R.poles()), np.sort_complex(low), rtol=1e-9)
    Rc = modal_truncation(tip, 4, select="lowest", dc_correction=True)
    assert Rc(0.0).real == pytest.approx(tip(0.0).real, rel=1e-9)
    Rd = modal_truncation(tip, 4)
    assert Rd.stable and Rd.info["select"] == "dominance"


# ----------------------------------------------------------------------------------------
# what is refused
# ----------------------------------------------------------------------------------------
def test_unsupported_systems_and_bad_options(tip):
    K = np.array([[1.0, -1.0], [-1.0, 1.0]])            # free-free: a rigid-body mode
    rigid = TransferFunction.from_matrices(np.eye(2), 0.1 * K, K, [0, 1], [0, 1])
    for call in (lambda: balanced_truncation(rigid, 1), lambda: modal_truncation(rigid, 1),
                 lambda: reduce_cf(rigid, 1, match_hz=[1.0])):
        with pytest.raises(ReductionError, match="rigid-body|singular"):
            call()
    with pytest.raises(ReductionError, match="even"):
        reduce_cf(tip, 3, i=3, j=1, match_hz=[1.0, 2.0])
    with pytest.raises(ReductionError, match=r"\(i \+ j\)/2 \+ m"):
        reduce_cf(tip, 4, i=2, j=2, match_hz=[1.0])
    n = 25                                               # 50 states: no num/den in floats
    Kc = 2 * np.eye(n) - np.eye(n, k=1) - np.eye(n, k=-1)
    big = TransferFunction.from_matrices(np.eye(n), 0.01 * Kc, Kc, np.eye(n)[-1], np.eye(n)[-1])
    with pytest.raises(ReductionError, match="lose all accuracy"):
        big.rational()
    rat = tip.rational(exact=False)                      # 10 states: float route, checked
    assert not rat.exact and rat.rel_error < 1e-8


# ----------------------------------------------------------------------------------------
# parameter variation and the command line
# ----------------------------------------------------------------------------------------
def test_robustness_report(chain):
    rep = robustness(chain, TIP_IN, TIP_OUT, 4, "k", factors=(0.7, 1.0, 1.3), freqs_hz=BAND)
    rows = {(r["method"], r["factor"]): r for r in rep["rows"]}
    assert set(rows) == {(m, f) for m in ("cf", "bt", "modal") for f in (0.7, 1.0, 1.3)}
    for m in ("cf", "bt", "modal"):
        nom = rows[(m, 1.0)]
        assert nom["parameter_effect"] == 0
        assert nom["fixed_rel_to_peak"] == pytest.approx(nom["rereduced_rel_to_peak"])
        for f in (0.7, 1.3):
            r = rows[(m, f)]
            assert r["parameter_effect"] > 0.1               # +-30 % stiffness moves the peaks
            assert r["rereduced_rel_to_peak"] < r["fixed_rel_to_peak"]
    assert all(rows[("cf", f)]["rereduced_stable"] for f in (0.7, 1.0, 1.3))


def _cli(argv):
    from kanegen.cli.reduce import add_reduce_parser
    ap = argparse.ArgumentParser(prog="kanegen")
    add_reduce_parser(ap.add_subparsers(dest="command", required=True))
    args = ap.parse_args(argv)
    return args.func(args)


def test_cli_reduce(chain, tmp_path, capsys, monkeypatch):
    import kanegen.cli.common
    from kanegen.errors import KanegenError
    monkeypatch.setattr(kanegen.cli.common, "load_model_arg", lambda name: chain)
    png = tmp_path / "bode.png"
    _cli(["reduce", "reduction_chain", "--input", "ground_acceleration", "--output",
          "m5.acceleration.x", "--order", "4", "--f", "0.2:12:200", "--json", "--plot",
          str(png), "--vary", "k=0.8"])
    out = json.loads(capsys.readouterr().out)
    assert [r["method"] for r in out["results"]] == ["cf", "bt", "modal"]
    assert all(r["order"] == 4 for r in out["results"]) and out["full_states"] == 10
    assert png.stat().st_size > 1000 and len(out["robustness"]["rows"]) == 6
    _cli(["reduce", "reduction_chain", "--input", TIP_IN, "--output", TIP_OUT, "--order", "3",
          "--method", "cf", "--match", "1.0,3.0"])
    text = capsys.readouterr().out
    assert "i=2 j=0 m=2 matched at 1, 3 Hz" in text
    with pytest.raises(KanegenError, match="--match expects"):
        _cli(["reduce", "x", "--input", TIP_IN, "--output", TIP_OUT, "--order", "3",
              "--match", "fast"])
