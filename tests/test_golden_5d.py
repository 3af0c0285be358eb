"""The 5d traces of tests/golden_5d.py are identical to the last bit to the stored copy."""

from __future__ import annotations

import numpy as np
import pytest

from tests import golden_5d


@pytest.fixture(scope="module")
def fresh():
    return golden_5d.make()


@pytest.mark.parametrize("run", list(golden_5d.RUNS))
def test_trace_is_bit_identical(fresh, run):
    with np.load(golden_5d.PATH) as stored:
        for array in golden_5d.ARRAYS:
            key = f"{run}/{array}"
            assert fresh[key].shape == stored[key].shape, key
            assert np.array_equal(fresh[key], stored[key]), (
                f"{key}: largest difference {np.max(np.abs(fresh[key] - stored[key])):.3g}"
            )
