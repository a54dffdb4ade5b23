"""Ready-made stages: the seed document's reference stage and multi-pinion variants.

The document (Table 1) gives no bearing stiffnesses.  The supports used here,
the same for every gear, reproduce all 18 frequencies of its Table 2 to within
0.05 Hz (see ``docs/validation.md``).
"""

from __future__ import annotations

from collections.abc import Callable

from .errors import ModelError
from .system import Gear, GearSystem, Mesh, SupportStiffness

__all__ = ["PRESETS", "four_pinion_stage", "preset", "reference_stage", "three_pinion_stage"]

_N_PER_UM = 1.0e6  # 1 N/µm in N/m

#: Supports that reproduce Table 2 (N/µm: x 270, y 200, z 170, wx 440, wy 710, u 0).
REFERENCE_SUPPORT = SupportStiffness(
    x=270 * _N_PER_UM, y=200 * _N_PER_UM, z=170 * _N_PER_UM, wx=440 * _N_PER_UM, wy=710 * _N_PER_UM, u=0.0
)


#: Geometry for drawing and mesh orders (the document gives none): normal module 3 mm at β = 30°,
#: α = 20°, so that the base radius 75 mm holds 47 teeth; face width 40 mm.
REFERENCE_TEETH = 47
REFERENCE_FACE_WIDTH_M = 0.04


def _table1_gear(name: str, torque_nm: float) -> Gear:
    return Gear(
        name=name,
        mass_kg=4.14,
        polar_inertia_kg_m2=0.0116,
        diametral_inertia_kg_m2=0.0058,
        base_radius_m=0.075,
        support_stiffness_n_per_m=REFERENCE_SUPPORT,
        torque_nm=torque_nm,
        teeth=REFERENCE_TEETH,
        face_width_m=REFERENCE_FACE_WIDTH_M,
    )


def _table1_mesh(driver: str, psi_deg: float) -> Mesh:
    return Mesh(
        driver=driver,
        driven="2",
        psi_deg=psi_deg,
        mean_stiffness_n_per_m=200 * _N_PER_UM,
        stiffness_amplitude_n_per_m=5 * _N_PER_UM,
        te_amplitude_m=1.0e-6,
    )


def _pinion_stage(name: str, psi_deg: list[float]) -> GearSystem:
    pinions = [str(i + 1) if i == 0 else str(i + 2) for i in range(len(psi_deg))]
    return GearSystem(
        name=name,
        helix_angle_deg=30.0,
        damping_ratio=0.02,
        gears=(_table1_gear("2", 0.0), *(_table1_gear(p, 1130.0) for p in pinions)),
        meshes=tuple(_table1_mesh(p, psi) for p, psi in zip(pinions, psi_deg, strict=True)),
    )


def reference_stage() -> GearSystem:
    """The seed document's stage: output gear 2, inputs 1 (ψ = 0°) and 3 (ψ = 180°).

    Table 1 of the document (m = 4.14 kg, J = 0.0116, I = 0.0058 kg·m²,
    r = 75 mm, km = 200 N/µm, ka = 5 N/µm, β = 30°, E = 1 µm, T1 = T3 = 1130 N·m,
    both meshes in phase), ζ = 0.02, and the supports of :data:`REFERENCE_SUPPORT`.

    Examples
    --------
    >>> import helidyn
    >>> stage = helidyn.reference_stage()
    >>> stage.dof_names[:6]
    ('x2', 'y2', 'z2', 'wx2', 'wy2', 'u2')
    """
    return _pinion_stage("reference", [0.0, 180.0])


def three_pinion_stage() -> GearSystem:
    """Three Table-1 pinions (1, 3, 4) at 0°, 120°, 240° around output gear 2."""
    return _pinion_stage("three_pinion", [0.0, 120.0, 240.0])


def four_pinion_stage() -> GearSystem:
    """Four Table-1 pinions (1, 3, 4, 5) at 0°, 90°, 180°, 270° around output gear 2."""
    return _pinion_stage("four_pinion", [0.0, 90.0, 180.0, 270.0])


#: Preset builders by name.
PRESETS: dict[str, Callable[[], GearSystem]] = {
    "reference": reference_stage,
    "three_pinion": three_pinion_stage,
    "four_pinion": four_pinion_stage,
}


def preset(name: str) -> GearSystem:
    """The preset called ``name`` (one of :data:`PRESETS`)."""
    try:
        return PRESETS[name]()
    except KeyError:
        raise ModelError(
            f"unknown preset {name!r}; presets are {', '.join(PRESETS)}", field="preset", value=name
        ) from None
