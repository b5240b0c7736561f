"""Measurement files as they come from test rigs: other encodings, coarse time stamps, large
sizes, angles in degrees."""
import warnings

import numpy as np
import pytest

import kanegen
from kanegen.errors import InputError
from kanegen.measure import compare, read_measurement, synthetic_measurement


@pytest.fixture(scope="module")
def pendulum():
    return kanegen.load("pendulum")


def _swing(pendulum, n=400, dt=0.01, amplitude=0.3):
    t = np.arange(n) * dt
    return synthetic_measurement(pendulum, t, ["bob_ry"], x0={"bob_ry": amplitude})


def _csv(data, scale=1.0, fmt="{:.9g}"):
    lines = ["t,bob_ry"] + [f"{fmt.format(t)},{v * scale:.9g}"
                            for t, v in zip(data.x, data.channels["bob_ry"], strict=True)]
    return "\n".join(lines) + "\n"


@pytest.mark.parametrize("encoding", ["utf-8-sig", "utf-16", "utf-16-le", "latin-1"])
def test_encodings_are_read(pendulum, tmp_path, encoding):
    data = _swing(pendulum)
    path = tmp_path / "rec.csv"
    path.write_bytes(_csv(data).encode(encoding))
    got = read_measurement(path, pendulum)
    assert np.allclose(got.channels["bob_ry"], data.channels["bob_ry"], rtol=1e-8)


def test_undecodable_header_is_named_not_a_traceback(pendulum, tmp_path):
    path = tmp_path / "rec.csv"
    rows = "".join(f"{i / 100},0\n" for i in range(20))
    path.write_bytes("t,bob_ry°\n".encode("latin-1") + rows.encode())
    with pytest.raises(InputError, match="unknown channel"):
        read_measurement(path, pendulum)


def test_time_printed_with_few_decimals_is_uniform(pendulum, tmp_path):
    """3 kHz at 7 decimals: steps 3.333e-4 s and 3.334e-4 s are one grid, rebuilt exactly."""
    dt = 1 / 3000
    data = _swing(pendulum, n=3000, dt=dt)
    path = tmp_path / "rec.csv"
    path.write_text(_csv(data, fmt="{:.7f}"))
    got = read_measurement(path, pendulum)
    assert np.allclose(np.diff(got.x), dt, rtol=1e-6, atol=0)
    # a missing sample is still refused
    lines = path.read_text().splitlines()
    path.write_text("\n".join(lines[:500] + lines[501:]) + "\n")
    with pytest.raises(InputError, match="not uniformly sampled"):
        read_measurement(path, pendulum)


def test_bad_cell_in_a_large_file_is_located(pendulum, tmp_path):
    data = _swing(pendulum, n=20000, dt=1e-3)
    text = _csv(data).splitlines()
    text[12345] = text[12345].split(",")[0] + ",abc"
    path = tmp_path / "rec.csv"
    path.write_text("\n".join(text) + "\n")
    with pytest.raises(InputError, match="line 12346.*'abc' is not a number|'abc'.*line"):
        read_measurement(path, pendulum)


def test_progress_is_reported_on_large_files(pendulum, tmp_path, monkeypatch):
    import kanegen.measure.files as v
    monkeypatch.setattr(v, "PROGRESS_BYTES", 100_000)
    data = _swing(pendulum, n=20000, dt=1e-3)
    path = tmp_path / "rec.csv"
    path.write_text(_csv(data))
    seen = []
    read_measurement(path, pendulum, progress=seen.append)
    assert len(seen) >= 3 and seen[-1] == 1.0 and seen == sorted(seen)


def test_angles_in_degrees_are_pointed_out(pendulum, tmp_path):
    data = _swing(pendulum, amplitude=0.2)
    path = tmp_path / "deg.csv"
    path.write_text(_csv(data, scale=180 / np.pi))        # 11.5 degrees: under any bound
    with warnings.catch_warnings(record=True):
        warnings.simplefilter("always")
        cmp = compare(pendulum, path)
    assert cmp.error > 1.0
    assert any("degrees" in w for w in cmp.warnings) and "degrees" in cmp.summary()
    path.write_text(_csv(data))
    assert compare(pendulum, path).warnings == []


from hypothesis import HealthCheck, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

CELLS = st.one_of(st.floats(allow_nan=True, allow_infinity=True).map(repr),
                  st.integers(-10**6, 10**6).map(str), st.sampled_from(["", " ", "abc", "1e400",
                                                                          "nan", "0x10", "1,2",
                                                                          '"3"', "\ufeff", "é"]))
HEADERS = st.lists(st.sampled_from(["t", "f", "bob_ry", "bob_ry.re", "bob_ry.im", "x", "", "t",
                                    "bob_ry/none", "ground_acceleration"]), min_size=1, max_size=4)


@settings(max_examples=120, deadline=3000, derandomize=True,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
@given(HEADERS, st.lists(st.lists(CELLS, min_size=1, max_size=4), max_size=40),
       st.sampled_from(["utf-8", "utf-16", "latin-1", "utf-8-sig"]), st.binary(max_size=16))
def test_fuzz_measurement_reader(pendulum, tmp_path, header, rows, encoding, tail):
    """Random CSV files: read, or refused with an InputError; never another exception."""
    text = ",".join(header) + "\n" + "".join(",".join(r) + "\n" for r in rows)
    path = tmp_path / "fuzz.csv"
    path.write_bytes(text.encode(encoding, errors="replace") + tail)
    try:
        read_measurement(path, pendulum)
    except InputError as exc:
        assert "\n" not in str(exc)
