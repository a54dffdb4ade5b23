"""The data model: gears, meshes and the gear system, validated once.

All quantities are SI and carry their unit in the field name.  A
:class:`GearSystem` is immutable; every ``with_*`` method returns a new,
re-validated system.  The JSON form (:meth:`GearSystem.to_dict` /
:meth:`GearSystem.from_dict`) is the one schema shared by the CLI, the REST API
and saved files.
"""

from __future__ import annotations

import dataclasses
import json
import math
import re
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from typing import TYPE_CHECKING, Any

from .errors import ModelError

if TYPE_CHECKING:
    from .assembly import Assembly

__all__ = [
    "COORDINATES",
    "MAX_HELIX_ANGLE_DEG",
    "MAX_TE_ORDER",
    "Gear",
    "GearSystem",
    "Mesh",
    "SupportStiffness",
    "TEHarmonic",
]

#: Highest transmission-error harmonic a mesh may carry.
MAX_TE_ORDER = 16

#: The six coordinates of every gear, in DOF order: translations, then the
#: rotations expressed as base-circle displacements (``wx = r·θx`` ...).
COORDINATES: tuple[str, ...] = ("x", "y", "z", "wx", "wy", "u")

#: Helix angles must lie in ``[0, MAX_HELIX_ANGLE_DEG)``.
MAX_HELIX_ANGLE_DEG = 60.0

_NAME_PATTERN = re.compile(r"^[A-Za-z0-9_\-]{1,32}$")


# --------------------------------------------------------------------------- checks
def _number(value: object, field_name: str) -> float:
    """Return ``value`` as a finite float, or raise naming the field."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ModelError(f"{field_name} must be a number, got {value!r}", field=field_name, value=value)
    number = float(value)
    if not math.isfinite(number):
        raise ModelError(f"{field_name} must be finite, got {value!r}", field=field_name, value=value)
    return number


def _positive(value: object, field_name: str) -> float:
    number = _number(value, field_name)
    if number <= 0.0:
        raise ModelError(f"{field_name} must be positive, got {value!r}", field=field_name, value=value)
    return number


def _non_negative(value: object, field_name: str) -> float:
    number = _number(value, field_name)
    if number < 0.0:
        raise ModelError(f"{field_name} must be >= 0, got {value!r}", field=field_name, value=value)
    return number


def _name(value: object, field_name: str) -> str:
    if not isinstance(value, str) or not _NAME_PATTERN.match(value):
        raise ModelError(
            f"{field_name} must be 1-32 characters of letters, digits, '_' or '-', got {value!r}",
            field=field_name,
            value=value,
        )
    return value


def _with_prefix(error: ModelError, prefix: str) -> ModelError:
    """Re-address an error raised by a part to its place in the whole."""
    inner = error.field or ""
    full = f"{prefix}.{inner}" if inner else prefix
    message = str(error)
    message = full + message[len(inner) :] if inner and message.startswith(inner) else f"{prefix}: {message}"
    return ModelError(message, field=full, value=error.value)


def _check_keys(data: Mapping[str, Any], allowed: Iterable[str], required: Iterable[str], where: str) -> None:
    if not isinstance(data, Mapping):
        raise ModelError(f"{where} must be a JSON object, got {data!r}", field=where, value=data)
    allowed_set = set(allowed)
    unknown = sorted(set(data) - allowed_set)
    if unknown:
        path = f"{where}.{unknown[0]}" if where else unknown[0]
        raise ModelError(
            f"{path} is an unknown field (allowed: {', '.join(sorted(allowed_set))})",
            field=path,
            value=data[unknown[0]],
        )
    for key in required:
        if key not in data:
            path = f"{where}.{key}" if where else key
            raise ModelError(f"{path} is required", field=path, value=None)


# --------------------------------------------------------------------------- parts
@dataclass(frozen=True)
class SupportStiffness:
    """Bearing (support) stiffness of one gear on each of its six coordinates.

    ``wx`` and ``wy`` act on the base-circle tilt displacements ``wx = r·θx``,
    ``wy = r·θy``: the angular stiffness is ``wx·r²`` N·m/rad.  ``u`` is the
    torsional support (usually 0: the train rotates freely).
    """

    x: float
    y: float
    z: float
    wx: float
    wy: float
    u: float = 0.0

    def __post_init__(self) -> None:
        for coordinate in COORDINATES:
            object.__setattr__(self, coordinate, _non_negative(getattr(self, coordinate), coordinate))

    def as_tuple(self) -> tuple[float, ...]:
        """The six stiffnesses in DOF order ``(x, y, z, wx, wy, u)``."""
        return tuple(getattr(self, coordinate) for coordinate in COORDINATES)

    def scaled(self, factor: float) -> SupportStiffness:
        """All six stiffnesses multiplied by ``factor``."""
        return SupportStiffness(*(factor * value for value in self.as_tuple()))

    def to_dict(self) -> dict[str, float]:
        return {coordinate: getattr(self, coordinate) for coordinate in COORDINATES}

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> SupportStiffness:
        _check_keys(data, COORDINATES, COORDINATES[:5], "")
        return cls(**{key: data[key] for key in data})


@dataclass(frozen=True)
class Gear:
    """One gear: a rigid body with six DOF on elastic supports.

    Parameters
    ----------
    name : str
        Unique name; DOF names are the coordinate plus this name (``"u2"``).
    mass_kg, polar_inertia_kg_m2, diametral_inertia_kg_m2, base_radius_m : float
        Positive and finite.
    support_stiffness_n_per_m : SupportStiffness or mapping
        Bearing stiffness per coordinate.
    torque_nm : float
        Driving torque of an input gear (positive drives its mesh into
        compression).  Must be 0 for gears that are driven: their torque is
        computed from the balance (:meth:`GearSystem.torques_nm`).
    teeth : int, optional
        Number of teeth (3..1000); used for geometry and mesh-frequency orders,
        not by the dynamics.
    face_width_m : float, optional
        Face width (> 0); geometry only.
    """

    name: str
    mass_kg: float
    polar_inertia_kg_m2: float
    diametral_inertia_kg_m2: float
    base_radius_m: float
    support_stiffness_n_per_m: SupportStiffness
    torque_nm: float = 0.0
    teeth: int | None = None
    face_width_m: float | None = None

    def __post_init__(self) -> None:
        _name(self.name, "name")
        if self.teeth is not None and (
            isinstance(self.teeth, bool) or not isinstance(self.teeth, int) or not 3 <= self.teeth <= 1000
        ):
            raise ModelError(
                f"teeth must be an integer from 3 to 1000, got {self.teeth!r}", field="teeth", value=self.teeth
            )
        if self.face_width_m is not None:
            object.__setattr__(self, "face_width_m", _positive(self.face_width_m, "face_width_m"))
        for attribute in ("mass_kg", "polar_inertia_kg_m2", "diametral_inertia_kg_m2", "base_radius_m"):
            object.__setattr__(self, attribute, _positive(getattr(self, attribute), attribute))
        object.__setattr__(self, "torque_nm", _number(self.torque_nm, "torque_nm"))
        support = self.support_stiffness_n_per_m
        if isinstance(support, Mapping):
            try:
                support = SupportStiffness.from_dict(support)
            except ModelError as error:
                raise _with_prefix(error, "support_stiffness_n_per_m") from None
        elif not isinstance(support, SupportStiffness):
            raise ModelError(
                f"support_stiffness_n_per_m must be an object with x, y, z, wx, wy, u, got {support!r}",
                field="support_stiffness_n_per_m",
                value=support,
            )
        object.__setattr__(self, "support_stiffness_n_per_m", support)

    def to_dict(self) -> dict[str, Any]:
        return {
            "name": self.name,
            "mass_kg": self.mass_kg,
            "polar_inertia_kg_m2": self.polar_inertia_kg_m2,
            "diametral_inertia_kg_m2": self.diametral_inertia_kg_m2,
            "base_radius_m": self.base_radius_m,
            "support_stiffness_n_per_m": self.support_stiffness_n_per_m.to_dict(),
            "torque_nm": self.torque_nm,
            "teeth": self.teeth,
            "face_width_m": self.face_width_m,
        }

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> Gear:
        names = [f.name for f in dataclasses.fields(cls)]
        _check_keys(data, names, names[:6], "")
        return cls(**data)


@dataclass(frozen=True)
class TEHarmonic:
    """A higher harmonic of the static transmission error: ``A·sin(p·ωt + φ)``.

    Parameters
    ----------
    order : int
        p, from 2 to :data:`MAX_TE_ORDER` (order 1 is the mesh's own ``te_amplitude_m``).
    amplitude_m : float
        A, >= 0.
    phase_deg : float
        φ.
    """

    order: int
    amplitude_m: float
    phase_deg: float = 0.0

    def __post_init__(self) -> None:
        if isinstance(self.order, bool) or not isinstance(self.order, int) or not 2 <= self.order <= MAX_TE_ORDER:
            raise ModelError(
                f"order must be an integer from 2 to {MAX_TE_ORDER}, got {self.order!r}",
                field="order",
                value=self.order,
            )
        object.__setattr__(self, "amplitude_m", _non_negative(self.amplitude_m, "amplitude_m"))
        object.__setattr__(self, "phase_deg", _number(self.phase_deg, "phase_deg"))

    def to_dict(self) -> dict[str, Any]:
        return {"order": self.order, "amplitude_m": self.amplitude_m, "phase_deg": self.phase_deg}


@dataclass(frozen=True)
class Mesh:
    """A helical gear mesh between a driver and a driven gear.

    The mesh stiffness is ``k(t) = km + ka·sin(ωt + φk)`` and the static
    transmission error ``e(t) = E·sin(ωt + φe)``, with ω = 2π·f_mesh.

    Parameters
    ----------
    driver, driven : str
        Gear names (distinct).
    psi_deg : float
        Angle of the gear pair about the driven gear's axis.
    mean_stiffness_n_per_m : float
        km, positive.
    stiffness_amplitude_n_per_m : float
        ka, with ``0 <= ka <= km`` so that ``k(t)`` never goes negative.
    te_amplitude_m : float
        E, >= 0.
    stiffness_phase_deg, te_phase_deg : float
        φk and φe.
    te_harmonics : sequence of TEHarmonic (or mappings), optional
        Higher harmonics of the transmission error, distinct orders >= 2.
    backlash_m : float
        Total backlash b along the line of action, >= 0.  0 (the default) is
        the linear model: the teeth never separate.  With b > 0 the mesh force
        is k(t)·(δ − b/2) for δ > b/2, zero inside the gap and k(t)·(δ + b/2)
        on back-side contact; only :func:`helidyn.simulate` and
        :func:`helidyn.nonlinear_sweep` model it (the linear analyses keep the
        drive-side contact of the static load).
    """

    driver: str
    driven: str
    psi_deg: float
    mean_stiffness_n_per_m: float
    stiffness_amplitude_n_per_m: float = 0.0
    te_amplitude_m: float = 0.0
    stiffness_phase_deg: float = 0.0
    te_phase_deg: float = 0.0
    te_harmonics: tuple[TEHarmonic, ...] = ()
    backlash_m: float = 0.0

    def __post_init__(self) -> None:
        _name(self.driver, "driver")
        if not isinstance(self.te_harmonics, (list, tuple)):
            raise ModelError(
                f"te_harmonics must be a list, got {self.te_harmonics!r}", field="te_harmonics", value=self.te_harmonics
            )
        harmonics = []
        for index, item in enumerate(self.te_harmonics):
            where = f"te_harmonics[{index}]"
            try:
                if isinstance(item, TEHarmonic):
                    harmonics.append(item)
                elif isinstance(item, Mapping):
                    _check_keys(item, ("order", "amplitude_m", "phase_deg"), ("order", "amplitude_m"), "")
                    harmonics.append(TEHarmonic(**item))
                else:
                    raise ModelError(f"must be an object with order, amplitude_m, phase_deg, got {item!r}", value=item)
            except ModelError as error:
                raise _with_prefix(error, where) from None
        orders = [h.order for h in harmonics]
        if len(set(orders)) != len(orders):
            raise ModelError(f"te_harmonics repeats an order: {orders}", field="te_harmonics", value=orders)
        object.__setattr__(self, "te_harmonics", tuple(harmonics))
        _name(self.driven, "driven")
        if self.driver == self.driven:
            raise ModelError(
                f"driven must differ from driver, both are {self.driver!r}",
                field="driven",
                value=self.driven,
            )
        object.__setattr__(self, "psi_deg", _number(self.psi_deg, "psi_deg"))
        object.__setattr__(
            self, "mean_stiffness_n_per_m", _positive(self.mean_stiffness_n_per_m, "mean_stiffness_n_per_m")
        )
        amplitude = _non_negative(self.stiffness_amplitude_n_per_m, "stiffness_amplitude_n_per_m")
        if amplitude > self.mean_stiffness_n_per_m:
            raise ModelError(
                f"stiffness_amplitude_n_per_m must not exceed mean_stiffness_n_per_m "
                f"({self.mean_stiffness_n_per_m!r}), got {amplitude!r}: k(t) would go negative",
                field="stiffness_amplitude_n_per_m",
                value=amplitude,
            )
        object.__setattr__(self, "stiffness_amplitude_n_per_m", amplitude)
        object.__setattr__(self, "te_amplitude_m", _non_negative(self.te_amplitude_m, "te_amplitude_m"))
        object.__setattr__(self, "stiffness_phase_deg", _number(self.stiffness_phase_deg, "stiffness_phase_deg"))
        object.__setattr__(self, "te_phase_deg", _number(self.te_phase_deg, "te_phase_deg"))
        object.__setattr__(self, "backlash_m", _non_negative(self.backlash_m, "backlash_m"))

    @property
    def name(self) -> str:
        """``"driver-driven"``, e.g. ``"1-2"``."""
        return f"{self.driver}-{self.driven}"

    def to_dict(self) -> dict[str, Any]:
        data = {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}
        data["te_harmonics"] = [h.to_dict() for h in self.te_harmonics]
        return data

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> Mesh:
        names = [f.name for f in dataclasses.fields(cls)]
        _check_keys(data, names, names[:4], "")
        return cls(**data)


# --------------------------------------------------------------------------- system
@dataclass(frozen=True)
class GearSystem:
    """A gear stage: gears on supports, coupled by helical meshes.

    Validated once at construction: field values, gear and mesh names, the mesh
    graph (no gear meshed twice with the same partner, no odd loops, one driven
    output per train) and that every gear is supported in every direction except
    the free rotation of the train.

    Examples
    --------
    >>> import helidyn
    >>> stage = helidyn.reference_stage()
    >>> [g.name for g in stage.gears]
    ['2', '1', '3']
    >>> round(stage.torques_nm()["2"], 3)
    2260.0
    >>> stage.with_asymmetry(0.1).gear("3").torque_nm
    1017.0
    """

    helix_angle_deg: float
    gears: tuple[Gear, ...]
    meshes: tuple[Mesh, ...]
    damping_ratio: float = 0.02
    name: str = "custom"
    pressure_angle_deg: float = 20.0
    _torques: tuple[float, ...] = field(init=False, repr=False, compare=False)
    _rotation_sign: tuple[float, ...] = field(init=False, repr=False, compare=False)
    _component: tuple[int, ...] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        helix = _number(self.helix_angle_deg, "helix_angle_deg")
        if not 0.0 <= helix < MAX_HELIX_ANGLE_DEG:
            raise ModelError(
                f"helix_angle_deg must be in [0, {MAX_HELIX_ANGLE_DEG:g}), got {self.helix_angle_deg!r}",
                field="helix_angle_deg",
                value=self.helix_angle_deg,
            )
        object.__setattr__(self, "helix_angle_deg", helix)
        damping = _number(self.damping_ratio, "damping_ratio")
        if not 0.0 <= damping < 1.0:
            raise ModelError(
                f"damping_ratio must be in [0, 1), got {self.damping_ratio!r}",
                field="damping_ratio",
                value=self.damping_ratio,
            )
        object.__setattr__(self, "damping_ratio", damping)
        pressure = _number(self.pressure_angle_deg, "pressure_angle_deg")
        if not 0.0 < pressure < 45.0:
            raise ModelError(
                f"pressure_angle_deg must be in (0, 45), got {self.pressure_angle_deg!r}",
                field="pressure_angle_deg",
                value=self.pressure_angle_deg,
            )
        object.__setattr__(self, "pressure_angle_deg", pressure)
        if not isinstance(self.name, str) or not self.name:
            raise ModelError(f"name must be a non-empty string, got {self.name!r}", field="name", value=self.name)
        object.__setattr__(self, "gears", tuple(self.gears))
        object.__setattr__(self, "meshes", tuple(self.meshes))
        if not self.gears:
            raise ModelError("gears must list at least one gear", field="gears", value=[])
        for index, gear in enumerate(self.gears):
            if not isinstance(gear, Gear):
                raise ModelError(f"gears[{index}] must be a Gear, got {gear!r}", field=f"gears[{index}]", value=gear)
        for index, mesh in enumerate(self.meshes):
            if not isinstance(mesh, Mesh):
                raise ModelError(f"meshes[{index}] must be a Mesh, got {mesh!r}", field=f"meshes[{index}]", value=mesh)
        self._check_graph()
        # Importing here keeps system.py free of numerics at import time.
        from .assembly import check_supported

        check_supported(self)

    # ------------------------------------------------------------------ graph
    def _check_graph(self) -> None:
        index_of: dict[str, int] = {}
        for index, gear in enumerate(self.gears):
            if gear.name in index_of:
                raise ModelError(
                    f"gears[{index}].name {gear.name!r} is already used by gears[{index_of[gear.name]}]",
                    field=f"gears[{index}].name",
                    value=gear.name,
                )
            index_of[gear.name] = index
        pairs: dict[frozenset[str], int] = {}
        neighbours: list[list[int]] = [[] for _ in self.gears]
        for index, mesh in enumerate(self.meshes):
            for role in ("driver", "driven"):
                gear_name = getattr(mesh, role)
                if gear_name not in index_of:
                    raise ModelError(
                        f"meshes[{index}].{role} names gear {gear_name!r}, which does not exist "
                        f"(gears: {', '.join(index_of)})",
                        field=f"meshes[{index}].{role}",
                        value=gear_name,
                    )
            pair = frozenset((mesh.driver, mesh.driven))
            if pair in pairs:
                raise ModelError(
                    f"meshes[{index}] repeats the pair {mesh.driver!r}-{mesh.driven!r} of meshes[{pairs[pair]}]",
                    field=f"meshes[{index}]",
                    value=mesh.name,
                )
            pairs[pair] = index
            a, b = index_of[mesh.driver], index_of[mesh.driven]
            neighbours[a].append(b)
            neighbours[b].append(a)

        # Rotation signs of the free rotation: driver and driven turn opposite ways.
        sign = [0.0] * len(self.gears)
        component = [-1] * len(self.gears)
        n_components = 0
        for start in range(len(self.gears)):
            if component[start] >= 0:
                continue
            component[start] = n_components
            sign[start] = 1.0
            stack = [start]
            while stack:
                here = stack.pop()
                for there in neighbours[here]:
                    if component[there] < 0:
                        component[there] = n_components
                        sign[there] = -sign[here]
                        stack.append(there)
                    elif sign[there] == sign[here]:
                        raise ModelError(
                            f"meshes: gears {self.gears[here].name!r} and {self.gears[there].name!r} close an odd "
                            "loop of external meshes, which locks the train",
                            field="meshes",
                            value=[m.name for m in self.meshes],
                        )
            n_components += 1

        is_driver = [False] * len(self.gears)
        is_driven = [False] * len(self.gears)
        for mesh in self.meshes:
            is_driver[index_of[mesh.driver]] = True
            is_driven[index_of[mesh.driven]] = True
        torques = [0.0] * len(self.gears)
        outputs: dict[int, int] = {}
        for index, gear in enumerate(self.gears):
            is_input = is_driver[index] and not is_driven[index]
            if is_input:
                torques[index] = gear.torque_nm
            elif gear.torque_nm != 0.0:
                role = (
                    "only driven"
                    if is_driven[index] and not is_driver[index]
                    else ("an idler" if is_driven[index] else "not meshed")
                )
                raise ModelError(
                    f"gears[{index}].torque_nm must be 0 for gear {gear.name!r}, which is {role}: only input "
                    f"gears (drivers that are never driven) take a torque, got {gear.torque_nm!r}",
                    field=f"gears[{index}].torque_nm",
                    value=gear.torque_nm,
                )
            if is_driven[index] and not is_driver[index]:
                if component[index] in outputs:
                    other = self.gears[outputs[component[index]]].name
                    raise ModelError(
                        f"meshes: gears {other!r} and {gear.name!r} are both only driven in one train, so the "
                        "torque balance cannot split the load between them",
                        field="meshes",
                        value=[m.name for m in self.meshes],
                    )
                outputs[component[index]] = index
        # Output torque from the balance on the free rotation: sum of sign*T/r = 0.
        for comp, out in outputs.items():
            moment = sum(
                sign[i] * torques[i] / self.gears[i].base_radius_m
                for i in range(len(self.gears))
                if component[i] == comp and i != out
            )
            torques[out] = -moment / sign[out] * self.gears[out].base_radius_m
        object.__setattr__(self, "_torques", tuple(torques))
        object.__setattr__(self, "_rotation_sign", tuple(sign))
        object.__setattr__(self, "_component", tuple(component))

    # ------------------------------------------------------------------ views
    @property
    def gear_names(self) -> tuple[str, ...]:
        return tuple(gear.name for gear in self.gears)

    @property
    def mesh_names(self) -> tuple[str, ...]:
        return tuple(mesh.name for mesh in self.meshes)

    @property
    def dof_names(self) -> tuple[str, ...]:
        """``("x2", "y2", ..., "u3")``: coordinate plus gear name, gear by gear."""
        return tuple(coordinate + gear.name for gear in self.gears for coordinate in COORDINATES)

    @property
    def n_dof(self) -> int:
        return 6 * len(self.gears)

    def gear(self, name: str) -> Gear:
        """The gear called ``name``."""
        for gear in self.gears:
            if gear.name == name:
                return gear
        raise ModelError(f"no gear named {name!r} (gears: {', '.join(self.gear_names)})", field="gear", value=name)

    def dof_index(self, name: str) -> int:
        """Index of a DOF by name (``"y2"``); raises ModelError naming the choices."""
        names = self.dof_names
        try:
            return names.index(name)
        except ValueError:
            raise ModelError(
                f"unknown DOF {name!r}; DOF names are {', '.join(names)}", field="outputs", value=name
            ) from None

    @property
    def input_gears(self) -> tuple[str, ...]:
        """Gears that drive and are never driven, in the order of the meshes list."""
        driven = {mesh.driven for mesh in self.meshes}
        seen: list[str] = []
        for mesh in self.meshes:
            if mesh.driver not in driven and mesh.driver not in seen:
                seen.append(mesh.driver)
        return tuple(seen)

    def torques_nm(self) -> dict[str, float]:
        """Torque on every gear: inputs as given, outputs from the balance, idlers 0."""
        return dict(zip(self.gear_names, self._torques, strict=True))

    @property
    def rotation_signs(self) -> tuple[float, ...]:
        """Sense (+1/-1) of each gear's u in the free rotation of its train."""
        return self._rotation_sign

    @property
    def train_of_gear(self) -> tuple[int, ...]:
        """Index of the connected gear train of each gear."""
        return self._component

    @cached_property
    def assembly(self) -> Assembly:
        """Matrices and vectors of this system (computed once, see :mod:`helidyn.assembly`)."""
        from .assembly import assemble

        return assemble(self)

    # ------------------------------------------------------------------ variants
    def replace(self, **changes: Any) -> GearSystem:
        """A copy with some top-level fields changed (re-validated)."""
        return dataclasses.replace(self, **changes)

    def with_gears(self, **changes: Any) -> GearSystem:
        """A copy with the same field changes applied to every gear."""
        return self.replace(gears=tuple(dataclasses.replace(g, **changes) for g in self.gears))

    def with_meshes(self, **changes: Any) -> GearSystem:
        """A copy with the same field changes applied to every mesh."""
        return self.replace(meshes=tuple(dataclasses.replace(m, **changes) for m in self.meshes))

    def with_support_scale(self, factor: float) -> GearSystem:
        """A copy with every support stiffness multiplied by ``factor`` (> 0)."""
        factor = _positive(factor, "factor")
        return self.replace(
            gears=tuple(
                dataclasses.replace(g, support_stiffness_n_per_m=g.support_stiffness_n_per_m.scaled(factor))
                for g in self.gears
            )
        )

    def with_input_torque(self, torque_nm: float) -> GearSystem:
        """A copy in which every input gear has the torque ``torque_nm``."""
        torque_nm = _number(torque_nm, "input_torque_nm")
        inputs = set(self.input_gears)
        return self.replace(
            gears=tuple(dataclasses.replace(g, torque_nm=torque_nm) if g.name in inputs else g for g in self.gears)
        )

    def with_asymmetry(self, asymmetry: float) -> GearSystem:
        """A copy whose second input carries ``(1 - asymmetry)`` × the first's torque.

        Parameters
        ----------
        asymmetry : float
            e = |T1 - T3| / T1 in [0, 1]; inputs are taken in the order of the
            meshes list.  Needs exactly two input gears.

        Examples
        --------
        >>> import helidyn
        >>> s = helidyn.reference_stage().with_asymmetry(0.2)
        >>> s.gear("1").torque_nm, s.gear("3").torque_nm
        (1130.0, 904.0)
        """
        asymmetry = _number(asymmetry, "asymmetry")
        if not 0.0 <= asymmetry <= 1.0:
            raise ModelError(f"asymmetry must be in [0, 1], got {asymmetry!r}", field="asymmetry", value=asymmetry)
        inputs = self.input_gears
        if len(inputs) != 2:
            raise ModelError(
                f"asymmetry needs a stage with exactly two input gears, this one has {len(inputs)} "
                f"({', '.join(inputs) or 'none'})",
                field="asymmetry",
                value=asymmetry,
            )
        first = self.gear(inputs[0]).torque_nm
        return self.replace(
            gears=tuple(
                dataclasses.replace(g, torque_nm=(1.0 - asymmetry) * first) if g.name == inputs[1] else g
                for g in self.gears
            )
        )

    # ------------------------------------------------------------------ JSON
    def to_dict(self) -> dict[str, Any]:
        """The JSON form (SI units, unit in each name)."""
        return {
            "name": self.name,
            "helix_angle_deg": self.helix_angle_deg,
            "damping_ratio": self.damping_ratio,
            "pressure_angle_deg": self.pressure_angle_deg,
            "gears": [gear.to_dict() for gear in self.gears],
            "meshes": [mesh.to_dict() for mesh in self.meshes],
        }

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> GearSystem:
        """Build and validate a system from its JSON form.

        Errors name the field by its path, e.g. ``gears[1].mass_kg``.
        """
        _check_keys(
            data,
            ("name", "helix_angle_deg", "damping_ratio", "pressure_angle_deg", "gears", "meshes"),
            ("helix_angle_deg", "gears", "meshes"),
            "system",
        )
        gears_data = data["gears"]
        meshes_data = data["meshes"]
        for key, value in (("gears", gears_data), ("meshes", meshes_data)):
            if not isinstance(value, list):
                raise ModelError(f"{key} must be a list, got {value!r}", field=key, value=value)
        gears = []
        for index, item in enumerate(gears_data):
            try:
                gears.append(Gear.from_dict(item))
            except ModelError as error:
                raise _with_prefix(error, f"gears[{index}]") from None
        meshes = []
        for index, item in enumerate(meshes_data):
            try:
                meshes.append(Mesh.from_dict(item))
            except ModelError as error:
                raise _with_prefix(error, f"meshes[{index}]") from None
        extra = {key: data[key] for key in ("name", "damping_ratio", "pressure_angle_deg") if key in data}
        return cls(helix_angle_deg=data["helix_angle_deg"], gears=tuple(gears), meshes=tuple(meshes), **extra)

    def to_json(self, indent: int | None = 2) -> str:
        return json.dumps(self.to_dict(), indent=indent)

    @classmethod
    def from_json(cls, text: str) -> GearSystem:
        try:
            data = json.loads(text)
        except json.JSONDecodeError as error:
            raise ModelError(f"invalid JSON: {error}", field="system", value=None) from None
        return cls.from_dict(data)

    @classmethod
    def load(cls, path: str | Path) -> GearSystem:
        """Read a system from a JSON file."""
        try:
            text = Path(path).read_text(encoding="utf-8")
        except OSError as error:
            raise ModelError(
                f"cannot read system file {str(path)!r}: {error.strerror}", field="system", value=str(path)
            ) from None
        return cls.from_json(text)

    def save(self, path: str | Path) -> None:
        """Write the system as JSON."""
        Path(path).write_text(self.to_json() + "\n", encoding="utf-8")
