"""Shared fixtures: the presets, built once per session (systems are immutable)."""

from __future__ import annotations

import pytest

import helidyn

#: The seed document's Table 2 (Hz), as published.
TABLE2_HZ = (
    0.0, 612.1, 891.5, 1019.9, 1029.1, 1071.7, 1106.2, 1285.3, 1285.3, 1285.3,
    2154.2, 2629.8, 3287.7, 3287.7, 3287.7, 4176.3, 4408.8, 4713.6,
)  # fmt: skip


@pytest.fixture(scope="session")
def reference() -> helidyn.GearSystem:
    return helidyn.reference_stage()


@pytest.fixture(scope="session")
def reference_modes(reference: helidyn.GearSystem) -> helidyn.ModalResult:
    return helidyn.modal_analysis(reference)


@pytest.fixture(scope="session")
def three_pinion() -> helidyn.GearSystem:
    return helidyn.three_pinion_stage()
