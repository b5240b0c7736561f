"""ISO 2631-1 W_k against the standard's tabulated weighting factors."""
import numpy as np
import pytest

from kanegen.analysis.iso2631 import weighted_rms, wk_response

# ISO 2631-1:1997 Table 3, W_k x 1000 at one-third-octave centre frequencies
TABLE = {0.5: 418, 1.0: 482, 2.0: 531, 4.0: 967, 5.0: 1039, 6.3: 1054, 8.0: 1036, 10.0: 988,
         12.5: 902, 16.0: 768, 20.0: 636, 31.5: 405, 50.0: 246, 80.0: 132}


def test_wk_matches_the_standard_table():
    f = np.array(list(TABLE))
    np.testing.assert_allclose(np.abs(wk_response(f)) * 1000, list(TABLE.values()), rtol=0.02)


def test_weighted_rms_of_a_sine():
    t = np.arange(0, 10, 1 / 500)
    a = 2.0 * np.sin(2 * np.pi * 4.0 * t)
    assert weighted_rms(t, a) == pytest.approx(2.0 / np.sqrt(2) * abs(wk_response(4.0)),
                                               rel=1e-6)
