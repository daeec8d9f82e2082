"""The detectors' compiled loops (rotor_twin/estimate/_detect_kernels.py): the band filter's
second-order sections against scipy.signal.sosfilt, state carried across chunks, to 1e-12."""

import numpy as np
from scipy import signal


def test_the_sections_are_scipys_sosfilt_across_chunks():
    from rotor_twin.estimate._detect_kernels import sos_cascade
    from rotor_twin.estimate.iso20816 import acceleration_filter, velocity_filter
    rng = np.random.default_rng(3)
    for sos in (velocity_filter(2000.0, 10.0, 1000.0 * 0.9, 4), acceleration_filter(2000.0, 0.1, 10.0, 4)):
        x = rng.standard_normal((5000, 3)) * 1e-3
        zi0 = signal.sosfilt_zi(sos)[:, :, None] * x[0][None, None, :]
        ref, _ = signal.sosfilt(sos, x, axis=0, zi=zi0)
        zi, out, k = zi0.copy(), [], 0
        while k < len(x):
            n = int(rng.integers(1, 400))
            y = np.empty((len(x[k:k + n]), 3))
            sos_cascade(np.ascontiguousarray(sos), np.ascontiguousarray(x[k:k + n]), zi, y)
            out.append(y)
            k += n
        got = np.concatenate(out)
        assert np.max(np.abs(got - ref)) <= 1e-12 * np.max(np.abs(ref))
