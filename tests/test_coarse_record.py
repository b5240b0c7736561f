"""The record diagnose's scans run on: the band a coarse record must keep, and the decimation.
Against closed forms: a free decay of known modes, a forced record of known band."""
import numpy as np

from kanegen.measure.diagnose.coarse import (
    COARSE_MIN_SAMPLES,
    MAX_DECIMATION,
    coarse_record,
    content_frequency,
    response_window,
)
from kanegen.measure.files import Measurement

RATE = 4000.0   # Hz


def free_decay(seconds=10.0, noise=0.005, seed=3):
    """Two lightly damped modes, 2 Hz and 9 Hz, released from an offset (the record starts
    at its largest value, where a periodic extension jumps)."""
    t = np.arange(int(seconds * RATE)) / RATE
    x = 0.03 * np.exp(-0.2 * t) * np.cos(2 * np.pi * 2.0 * t) + \
        0.01 * np.exp(-0.5 * t) * np.cos(2 * np.pi * 9.0 * t)
    x = x + noise * np.std(x) * np.random.default_rng(seed).standard_normal(len(t))
    return Measurement("time", t, {"x": x}, {}, "decay.csv")


def test_the_band_of_a_free_decay_is_its_modes_not_the_records_ends():
    # the energy of a damped mode beyond f falls as 1/f^4 once the record's two ends meet
    # (an FFT's periodic extension jumps from the last sample to the first: a 1/f^2 tail that
    # put 0.1 % of this record's energy above 53 Hz)
    top = content_frequency(free_decay())
    assert 9.0 <= top < 20.0


def test_a_free_decay_is_decimated_and_keeps_its_start():
    data = free_decay()
    coarse, D, _ = coarse_record(data)
    assert D == MAX_DECIMATION and len(coarse.x) >= COARSE_MIN_SAMPLES
    assert coarse.x[0] == data.x[0] and np.allclose(np.diff(coarse.x), D / RATE)
    assert np.array_equal(coarse.channels["x"], data.channels["x"][::D])


def test_a_record_with_content_near_its_nyquist_rate_is_kept_whole():
    t = np.arange(20_000) / RATE
    x = np.sin(2 * np.pi * 3.0 * t) + 0.3 * np.sin(2 * np.pi * 300.0 * t)   # 4 % of the energy
    coarse, D, _ = coarse_record(Measurement("time", t, {"x": x}, {}, "fast.csv"))
    assert D == 1 and coarse.x is t


def test_no_coarse_record_is_shorter_than_its_minimum():
    data = free_decay(seconds=3.0)     # 12,000 samples: a band that would allow D = 8
    coarse, D, _ = coarse_record(data)
    assert D == len(data.x) // COARSE_MIN_SAMPLES == 3


def test_a_measured_input_is_low_passed_before_it_is_decimated():
    # a 5 Hz input with a 600 Hz ripple carrying 0.01 % of its energy: the band is 5 Hz, and
    # the ripple would alias at the coarse rate unless filtered out first
    t = np.arange(40_000) / RATE
    base = np.sin(2 * np.pi * 5.0 * t)
    ripple = 0.01 * np.sin(2 * np.pi * 600.0 * t)
    data = Measurement("time", t, {"x": base}, {"ground_acceleration": base + ripple}, "in.csv")
    coarse, D, _ = coarse_record(data)
    assert D == MAX_DECIMATION
    kept = coarse.inputs["ground_acceleration"][200:-200]   # away from the filter's ends
    assert np.max(np.abs(kept - base[::D][200:-200])) < 1e-3


def test_a_free_decay_is_windowed_where_its_energy_is():
    # a decay at 0.2 /s over 60 s: 95 % of its energy above the noise within 7.5 s; the
    # window keeps at least the coarse record's minimum, and a forced record is never windowed
    data = free_decay(seconds=60.0)
    coarse, D, W = coarse_record(data, free=True)
    assert D == MAX_DECIMATION and W == COARSE_MIN_SAMPLES * D < len(data.x)
    assert len(coarse.x) == COARSE_MIN_SAMPLES and coarse.x[0] == data.x[0]
    assert coarse_record(data)[2] == len(data.x)


def test_a_sustained_response_is_not_windowed():
    t = np.arange(120_000) / RATE
    x = np.sin(2 * np.pi * 2.0 * t) * (1 + 0.2 * np.sin(2 * np.pi * 0.05 * t))
    data = Measurement("time", t, {"x": x}, {}, "steady.csv")
    assert response_window(data) > 0.9 * len(t)
    assert coarse_record(data, free=True)[2] == len(t)
