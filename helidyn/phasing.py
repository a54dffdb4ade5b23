"""Mesh phasing: the phase of each mesh's excitation from the tooth positions.

Several pinions on one gear do not mesh in phase in general.  If the gear has
N teeth, a pinion at ψ engages a tooth N·Δψ/360° pitches after one at ψ − Δψ,
so its mesh cycle (stiffness variation and transmission error alike) lags by
360°·frac(N·Δψ/360°).  With N even and pinions 180° apart the meshes are in
phase, as the seed document assumes; with N odd they are in anti-phase, and a
symmetric load then excites the Type A modes instead of the Type B ones.
"""

from __future__ import annotations

import dataclasses
import math
from typing import TYPE_CHECKING

from .errors import ModelError

if TYPE_CHECKING:
    from .system import GearSystem

__all__ = ["mesh_phases_deg", "with_tooth_phasing"]


def mesh_phases_deg(system: GearSystem) -> list[float]:
    """Mesh-cycle phase of every mesh, degrees in [0, 360), from the driven gears' teeth.

    The first mesh on each driven gear is the reference (phase 0).

    Examples
    --------
    >>> import helidyn
    >>> mesh_phases_deg(helidyn.reference_stage())      # 47 teeth, pinions 180° apart
    [0.0, 180.0]
    """
    reference: dict[str, float] = {}
    phases = []
    for index, mesh in enumerate(system.meshes):
        teeth = system.gear(mesh.driven).teeth
        if teeth is None:
            raise ModelError(
                f"gear {mesh.driven!r} needs 'teeth' to phase meshes[{index}]",
                field=f"gears.{mesh.driven}.teeth",
                value=None,
            )
        origin = reference.setdefault(mesh.driven, mesh.psi_deg)
        pitches = teeth * (mesh.psi_deg - origin) / 360.0
        fraction = pitches - math.floor(pitches)
        if math.isclose(fraction, 1.0, abs_tol=1e-12) or math.isclose(fraction, 0.0, abs_tol=1e-12):
            fraction = 0.0
        phases.append(360.0 * fraction)
    return phases


def with_tooth_phasing(system: GearSystem) -> GearSystem:
    """A copy whose meshes' stiffness and transmission-error phases follow the tooth positions.

    Each mesh keeps its own offset between stiffness and transmission-error
    phase; the mesh-cycle lag of :func:`mesh_phases_deg` is added to both.
    """
    phases = mesh_phases_deg(system)
    meshes = tuple(
        dataclasses.replace(
            mesh,
            stiffness_phase_deg=mesh.stiffness_phase_deg + lag,
            te_phase_deg=mesh.te_phase_deg + lag,
        )
        for mesh, lag in zip(system.meshes, phases, strict=True)
    )
    return system.replace(meshes=meshes)
