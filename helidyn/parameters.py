"""Named parameters of a system, for studies and batch jobs.

One vocabulary, shared by :func:`helidyn.study`, batch job specs and the API:

* ``asymmetry`` (the second input gets (1 − e) × the first's torque),
  ``input_torque_nm`` (every input gear), ``helix_angle_deg``, ``damping_ratio``,
  ``pressure_angle_deg``;
* ``mean_stiffness_n_per_m``, ``stiffness_amplitude_n_per_m``, ``te_amplitude_m``,
  ``stiffness_phase_deg``, ``te_phase_deg``, ``backlash_m`` and ``ka_over_km`` (every mesh);
* ``support_stiffness_n_per_m.x`` (… ``.y``, ``.z``, ``.wx``, ``.wy``, ``.u``; every
  gear) and ``support_scale`` (all supports of every gear multiplied);
* per gear or mesh: ``gears.<name>.<field>`` (``gears.2.mass_kg``,
  ``gears.1.support_stiffness_n_per_m.y``) and ``meshes.<index>.<field>``
  (``meshes.0.psi_deg``, and ``meshes.1.phase_deg``, which sets the stiffness
  and transmission-error phases of that mesh together).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from typing import Any

from .errors import ModelError
from .system import COORDINATES, Gear, GearSystem, Mesh

__all__ = ["PARAMETERS", "apply_parameter", "apply_parameters", "check_parameter"]

_SYSTEM_FIELDS = ("helix_angle_deg", "damping_ratio", "pressure_angle_deg")
_MESH_FIELDS = (
    "mean_stiffness_n_per_m",
    "stiffness_amplitude_n_per_m",
    "te_amplitude_m",
    "stiffness_phase_deg",
    "te_phase_deg",
    "backlash_m",
)
_GEAR_FIELDS = (
    "mass_kg",
    "polar_inertia_kg_m2",
    "diametral_inertia_kg_m2",
    "base_radius_m",
    "torque_nm",
    "face_width_m",
)

#: Names that apply to the whole system (per-gear and per-mesh forms come on top).
PARAMETERS: tuple[str, ...] = (
    "asymmetry",
    "input_torque_nm",
    *_SYSTEM_FIELDS,
    *_MESH_FIELDS,
    "ka_over_km",
    "support_scale",
    *(f"support_stiffness_n_per_m.{c}" for c in COORDINATES),
)


def _unknown(name: str) -> ModelError:
    return ModelError(
        f"unknown parameter {name!r}; known: {', '.join(PARAMETERS)}, gears.<name>.<field>, meshes.<index>.<field>",
        field="parameter",
        value=name,
    )


def _with_support(gear: Gear, coordinate: str, value: float) -> Gear:
    return dataclasses.replace(
        gear, support_stiffness_n_per_m=dataclasses.replace(gear.support_stiffness_n_per_m, **{coordinate: value})
    )


def _gear_change(gear: Gear, rest: str, value: Any) -> Gear:
    if rest in _GEAR_FIELDS or rest == "teeth":
        return dataclasses.replace(gear, **{rest: value})
    prefix = "support_stiffness_n_per_m."
    if rest.startswith(prefix) and rest[len(prefix) :] in COORDINATES:
        return _with_support(gear, rest[len(prefix) :], value)
    raise ModelError(f"unknown gear field {rest!r}", field="parameter", value=rest)


def _mesh_change(mesh: Mesh, rest: str, value: Any) -> Mesh:
    if rest in _MESH_FIELDS or rest == "psi_deg":
        return dataclasses.replace(mesh, **{rest: value})
    if rest == "ka_over_km":
        return dataclasses.replace(mesh, stiffness_amplitude_n_per_m=value * mesh.mean_stiffness_n_per_m)
    if rest == "phase_deg":
        return dataclasses.replace(mesh, stiffness_phase_deg=value, te_phase_deg=value)
    raise ModelError(f"unknown mesh field {rest!r}", field="parameter", value=rest)


def check_parameter(system: GearSystem, name: str) -> None:
    """Raise :class:`ModelError` if ``name`` is not a parameter of ``system``."""
    if not isinstance(name, str):
        raise _unknown(repr(name))
    if name in PARAMETERS:
        return
    head, _, rest = name.partition(".")
    key, _, field = rest.partition(".")
    if head == "gears" and field:
        if key not in system.gear_names:
            raise ModelError(f"parameter {name!r}: no gear named {key!r}", field="parameter", value=name)
        if not (field in (*_GEAR_FIELDS, "teeth") or field in (f"support_stiffness_n_per_m.{c}" for c in COORDINATES)):
            raise ModelError(f"parameter {name!r}: unknown gear field {field!r}", field="parameter", value=name)
        return
    if head == "meshes" and field:
        if not key.isdigit() or int(key) >= len(system.meshes):
            raise ModelError(f"parameter {name!r}: no mesh number {key!r}", field="parameter", value=name)
        if field not in (*_MESH_FIELDS, "psi_deg", "ka_over_km", "phase_deg"):
            raise ModelError(f"parameter {name!r}: unknown mesh field {field!r}", field="parameter", value=name)
        return
    raise _unknown(name)


def apply_parameter(system: GearSystem, name: str, value: Any) -> GearSystem:
    """A copy of ``system`` with the named parameter set to ``value`` (re-validated).

    Examples
    --------
    >>> import helidyn
    >>> s = apply_parameter(helidyn.reference_stage(), "support_stiffness_n_per_m.y", 1e8)
    >>> {g.support_stiffness_n_per_m.y for g in s.gears}
    {100000000.0}
    >>> apply_parameter(s, "gears.2.mass_kg", 5.0).gear("2").mass_kg
    5.0
    """
    check_parameter(system, name)
    if name == "asymmetry":
        return system.with_asymmetry(value)
    if name == "input_torque_nm":
        return system.with_input_torque(value)
    if name in _SYSTEM_FIELDS:
        return system.replace(**{name: value})
    if name in _MESH_FIELDS or name == "ka_over_km":
        return system.replace(meshes=tuple(_mesh_change(m, name, value) for m in system.meshes))
    if name == "support_scale":
        return system.with_support_scale(value)
    if name.startswith("support_stiffness_n_per_m."):
        coordinate = name.split(".", 1)[1]
        return system.replace(gears=tuple(_with_support(g, coordinate, value) for g in system.gears))
    head, key, field = name.split(".", 2)
    if head == "gears":
        return system.replace(gears=tuple(_gear_change(g, field, value) if g.name == key else g for g in system.gears))
    index = int(key)
    return system.replace(
        meshes=tuple(_mesh_change(m, field, value) if i == index else m for i, m in enumerate(system.meshes))
    )


def apply_parameters(system: GearSystem, values: Mapping[str, Any]) -> GearSystem:
    """Apply several parameters in turn; ``asymmetry`` goes last (it scales the set torques)."""
    ordered = sorted(values.items(), key=lambda item: item[0] == "asymmetry")
    for name, value in ordered:
        system = apply_parameter(system, name, value)
    return system
