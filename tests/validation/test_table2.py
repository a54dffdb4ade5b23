"""The seed document's Table 2, with the supports of the notes."""

from __future__ import annotations

import numpy as np

import helidyn
from tests.conftest import TABLE2_HZ


def test_all_18_frequencies_within_0_05_percent(reference_modes: helidyn.ModalResult) -> None:
    model = reference_modes.frequencies_hz
    published = np.array(TABLE2_HZ)
    assert model.size == published.size == 18
    assert abs(model[0]) < 1e-3
    relative = np.abs(model[1:] / published[1:] - 1)
    assert relative.max() < 5e-4, dict(zip(published[1:], model[1:], strict=False))


def test_within_0_05_hz(reference_modes: helidyn.ModalResult) -> None:
    # Table 2 is printed to 0.1 Hz; the supports reproduce it to rounding.
    np.testing.assert_allclose(reference_modes.frequencies_hz, TABLE2_HZ, atol=0.05)


def test_suppressed_modes_are_type_a(reference_modes: helidyn.ModalResult) -> None:
    """The document names 612, 2154 (and later 4714) Hz as the modes that asymmetry excites."""
    f = reference_modes.frequencies_hz
    for target in (612.1, 2154.2, 4713.6):
        i = int(np.argmin(np.abs(f - target)))
        assert reference_modes.symmetry[i] == "A" and reference_modes.kind[i] == "mesh"
    for target in (891.5, 2629.8):
        i = int(np.argmin(np.abs(f - target)))
        assert reference_modes.symmetry[i] == "B" and reference_modes.kind[i] == "mesh"
