"""Parameter studies (modes tracked by MAC, response peaks) and the Campbell diagram."""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
from scipy.optimize import linear_sum_assignment

from .errors import ModelError
from .modal import ModalResult, modal_analysis
from .parameters import apply_parameter, check_parameter
from .response import ProgressCallback, as_frequencies, default_outputs, forced_response

if TYPE_CHECKING:
    from .system import GearSystem

__all__ = ["CampbellDiagram", "Crossing", "StudyResult", "campbell", "mac_matrix", "study"]

STUDY_ANALYSES = ("modes", "peaks")


def mac_matrix(first: np.ndarray, second: np.ndarray, mass_diag: np.ndarray) -> np.ndarray:
    """Mass-weighted modal assurance criterion between the columns of two shape matrices.

    ``MAC[i, j] = (φiᵀ M ψj)² / ((φiᵀ M φi)(ψjᵀ M ψj))``, 1 for identical shapes.
    """
    cross = first.T @ (mass_diag[:, None] * second)
    norm_a = np.einsum("ij,ij->j", first, mass_diag[:, None] * first)
    norm_b = np.einsum("ij,ij->j", second, mass_diag[:, None] * second)
    result: np.ndarray = cross**2 / np.outer(norm_a, norm_b)
    return result


@dataclass(frozen=True, eq=False)
class StudyResult:
    """A one-parameter study.

    Attributes
    ----------
    parameter : str
    values : ndarray, shape (n_values,)
    frequencies_hz : ndarray, shape (n_values, n_modes)
        Column ``c`` follows mode ``c`` of the first value by MAC through
        crossings and veering (``sorted_frequencies_hz`` is plain ascending).
    mac : ndarray, shape (n_values - 1, n_modes)
        MAC of each tracked mode between consecutive values (low: take finer steps).
    symmetry, kind : list of tuples
        Per value, per tracked mode.
    peak_rms_m : dict of ndarray, optional
        Per output DOF, the largest RMS over the sweep at each value.
    peak_frequency_hz : dict of ndarray, optional
        Where that largest RMS is.
    max_dynamic_factor : dict of ndarray, optional
        Per mesh, the largest dynamic factor over the sweep.
    """

    parameter: str
    values: np.ndarray
    frequencies_hz: np.ndarray
    sorted_frequencies_hz: np.ndarray
    mac: np.ndarray
    symmetry: list[tuple[str | None, ...]]
    kind: list[tuple[str, ...]]
    peak_rms_m: dict[str, np.ndarray] = field(default_factory=dict)
    peak_frequency_hz: dict[str, np.ndarray] = field(default_factory=dict)
    max_dynamic_factor: dict[str, np.ndarray] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        def clean(values: np.ndarray) -> list[float | None]:
            return [None if not math.isfinite(v) else v for v in values.tolist()]

        return {
            "parameter": self.parameter,
            "values": self.values.tolist(),
            "frequencies_hz": self.frequencies_hz.tolist(),
            "sorted_frequencies_hz": self.sorted_frequencies_hz.tolist(),
            "mac": self.mac.tolist(),
            "symmetry": [list(row) for row in self.symmetry],
            "kind": [list(row) for row in self.kind],
            "peak_rms_m": {k: clean(v) for k, v in self.peak_rms_m.items()},
            "peak_frequency_hz": {k: clean(v) for k, v in self.peak_frequency_hz.items()},
            "max_dynamic_factor": {k: clean(v) for k, v in self.max_dynamic_factor.items()},
        }


def study(
    system: GearSystem,
    parameter: str,
    values: Sequence[float] | np.ndarray,
    analyses: Sequence[str] = ("modes",),
    frequencies_hz: Sequence[float] | np.ndarray | None = None,
    outputs: Sequence[str] | None = None,
    progress: ProgressCallback | None = None,
) -> StudyResult:
    """Vary one parameter and follow the modes (by MAC) and, optionally, the response peaks.

    Parameters
    ----------
    system : GearSystem
    parameter : str
        A name of :mod:`helidyn.parameters` (``"helix_angle_deg"``, ``"asymmetry"``,
        ``"support_stiffness_n_per_m.y"``, ``"gears.2.mass_kg"``, ...).
    values : array_like
        Parameter values, in the order to follow them (finer steps track better).
    analyses : sequence of {"modes", "peaks"}
        Modes are always computed (for tracking); "peaks" adds a forced-response
        sweep per value.
    frequencies_hz : array_like, optional
        Sweep for "peaks" (default 500 points over 10-5000 Hz).
    outputs : sequence of str, optional
        DOFs for "peaks" (default z2, u2, y2, wy2 when present).

    Returns
    -------
    StudyResult

    Examples
    --------
    >>> import helidyn
    >>> result = helidyn.study(helidyn.reference_stage(), "helix_angle_deg", [20.0, 25.0, 30.0])
    >>> bool(result.frequencies_hz[0, 1] > result.frequencies_hz[2, 1])  # mode 2 falls as β rises
    True
    """
    check_parameter(system, parameter)
    unknown = [a for a in analyses if a not in STUDY_ANALYSES]
    if unknown:
        raise ModelError(
            f"unknown analysis {unknown[0]!r}; analyses are {', '.join(STUDY_ANALYSES)}",
            field="analyses",
            value=unknown[0],
        )
    try:
        grid = np.asarray(values, dtype=float)
    except (TypeError, ValueError):
        raise ModelError(f"values must be numbers, got {values!r}", field="values", value=None) from None
    if grid.ndim != 1 or grid.size == 0 or not np.all(np.isfinite(grid)):
        raise ModelError("values must be a non-empty list of finite numbers", field="values", value=None)
    want_peaks = "peaks" in analyses
    sweep = as_frequencies(frequencies_hz) if frequencies_hz is not None else np.linspace(10.0, 5000.0, 500)
    names = list(outputs) if outputs is not None else list(default_outputs(system))
    for name in names:
        system.dof_index(name)

    results: list[ModalResult] = []
    peaks: dict[str, list[float]] = {n: [] for n in names}
    where: dict[str, list[float]] = {n: [] for n in names}
    factors: dict[str, list[float]] = {m: [] for m in system.mesh_names}
    for step, value in enumerate(grid):
        try:
            variant = apply_parameter(system, parameter, float(value))
        except ModelError as error:
            raise ModelError(f"{parameter} = {float(value):g}: {error}", field="values", value=float(value)) from None
        results.append(modal_analysis(variant))
        if want_peaks:
            response = forced_response(variant, sweep)
            for name in names:
                rms = response.rms(name)
                best = int(np.argmax(rms))
                peaks[name].append(float(rms[best]))
                where[name].append(float(sweep[best]))
            for i, mesh in enumerate(response.mesh_names):
                column = response.dynamic_factor[:, i]
                factors[mesh].append(float(np.nanmax(column)) if np.any(np.isfinite(column)) else math.nan)
        if progress is not None:
            progress(step + 1, grid.size)

    n_modes = results[0].n_modes
    if any(r.n_modes != n_modes for r in results):
        raise ModelError(
            f"{parameter} changes the number of modes; track a parameter that keeps the layout",
            field="parameter",
            value=parameter,
        )
    mass = system.assembly.mass_diag
    order = [np.arange(n_modes)]
    macs = []
    for previous, current in itertools.pairwise(results):
        mac = mac_matrix(previous.shapes[:, order[-1]], current.shapes, mass)
        rows, cols = linear_sum_assignment(-mac)
        follow = cols[np.argsort(rows)]
        macs.append(mac[np.arange(n_modes), follow])
        order.append(follow)
    tracked = np.array([r.frequencies_hz[o] for r, o in zip(results, order, strict=True)])
    return StudyResult(
        parameter=parameter,
        values=grid,
        frequencies_hz=tracked,
        sorted_frequencies_hz=np.array([r.frequencies_hz for r in results]),
        mac=np.array(macs) if macs else np.zeros((0, n_modes)),
        symmetry=[tuple(r.symmetry[i] for i in o) for r, o in zip(results, order, strict=True)],
        kind=[tuple(r.kind[i] for i in o) for r, o in zip(results, order, strict=True)],
        peak_rms_m={k: np.array(v) for k, v in peaks.items()} if want_peaks else {},
        peak_frequency_hz={k: np.array(v) for k, v in where.items()} if want_peaks else {},
        max_dynamic_factor={k: np.array(v) for k, v in factors.items()} if want_peaks else {},
    )


# ----------------------------------------------------------------------------- Campbell
@dataclass(frozen=True)
class Crossing:
    """A mesh order (or shaft order) line meeting a natural frequency."""

    source: str  # "mesh" or "shaft <gear>"
    order: int
    speed_rpm: float
    frequency_hz: float
    mode_index: int
    symmetry: str | None
    kind: str
    mesh_energy_fraction: float
    excitation_n: float  # RMS mesh force this mode carries at that order there (largest mesh), N; 0 for shaft orders

    def to_dict(self) -> dict[str, Any]:
        return dict(self.__dict__)


@dataclass(frozen=True, eq=False)
class CampbellDiagram:
    """Natural frequencies against input speed, with mesh- and shaft-order lines.

    Attributes
    ----------
    speed_rpm : ndarray
        Input (first pinion) speeds.
    natural_frequencies_hz : ndarray
        The model has no speed-dependent terms, so these are constant lines.
    mesh_order_hz : dict
        ``{k: f}`` with f = k·N·n/60 over ``speed_rpm`` (N: the input pinion's teeth).
    shaft_order_hz : dict
        ``{gear: f}``: each gear's rotation frequency over ``speed_rpm``.
    crossings : list of Crossing
        Ranked by excitation (largest first).
    """

    speed_rpm: np.ndarray
    natural_frequencies_hz: np.ndarray
    symmetry: tuple[str | None, ...]
    kind: tuple[str, ...]
    mesh_order_hz: dict[int, np.ndarray]
    shaft_order_hz: dict[str, np.ndarray]
    crossings: list[Crossing]

    def to_dict(self) -> dict[str, Any]:
        return {
            "speed_rpm": self.speed_rpm.tolist(),
            "natural_frequencies_hz": self.natural_frequencies_hz.tolist(),
            "symmetry": list(self.symmetry),
            "kind": list(self.kind),
            "mesh_order_hz": {str(k): v.tolist() for k, v in self.mesh_order_hz.items()},
            "shaft_order_hz": {k: v.tolist() for k, v in self.shaft_order_hz.items()},
            "crossings": [c.to_dict() for c in self.crossings],
        }


def campbell(
    system: GearSystem,
    speed_min_rpm: float,
    speed_max_rpm: float,
    orders: Sequence[int] = (1, 2, 3),
    n_points: int = 200,
) -> CampbellDiagram:
    """Campbell (interference) diagram of a stage over an input-speed range.

    The mesh frequency is N·n/60 with N the teeth and n the speed (rpm) of the
    first input gear; every gear's shaft frequency follows from the tooth
    ratios.  A crossing of mesh order k with a mode at fn is at n = 60·fn/(k·N);
    its excitation is the largest RMS dynamic mesh force of the steady state
    there (harmonic balance), so that modes no mesh deforms and modes a
    symmetric stage does not excite rank last.

    Examples
    --------
    >>> import helidyn
    >>> diagram = helidyn.campbell(helidyn.reference_stage(), 100.0, 8000.0)
    >>> top = diagram.crossings[0]
    >>> top.order, top.symmetry, round(top.frequency_hz, 1)
    (1, 'B', 2629.8)
    """
    for name, value in (("speed_min_rpm", speed_min_rpm), ("speed_max_rpm", speed_max_rpm)):
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) or value <= 0:
            raise ModelError(f"{name} must be a positive number, got {value!r}", field=name, value=value)
    if not speed_max_rpm > speed_min_rpm:
        raise ModelError(
            f"speed_max_rpm must exceed speed_min_rpm, got {speed_max_rpm!r}",
            field="speed_max_rpm",
            value=speed_max_rpm,
        )
    if not orders or any(isinstance(k, bool) or not isinstance(k, int) or not 1 <= k <= 20 for k in orders):
        raise ModelError(f"orders must be integers from 1 to 20, got {list(orders)!r}", field="orders", value=None)
    inputs = system.input_gears
    if not inputs:
        raise ModelError(
            "a Campbell diagram needs an input gear (a driver that is never driven)", field="system", value=None
        )
    teeth = {g.name: g.teeth for g in system.gears}
    missing = [name for name, n in teeth.items() if n is None]
    if missing:
        raise ModelError(
            f"gear {missing[0]!r} needs 'teeth' for a Campbell diagram", field=f"gears.{missing[0]}.teeth", value=None
        )
    pinion = inputs[0]
    n_pinion = float(teeth[pinion] or 0)
    speed = np.linspace(float(speed_min_rpm), float(speed_max_rpm), int(n_points))
    mesh_order = {int(k): k * n_pinion * speed / 60.0 for k in orders}
    # Shaft speeds from tooth ratios along the mesh graph (magnitudes only).
    rpm_ratio = {pinion: 1.0}
    changed = True
    while changed:
        changed = False
        for mesh in system.meshes:
            for a, b in ((mesh.driver, mesh.driven), (mesh.driven, mesh.driver)):
                if a in rpm_ratio and b not in rpm_ratio:
                    rpm_ratio[b] = rpm_ratio[a] * float(teeth[a] or 0) / float(teeth[b] or 1)
                    changed = True
    shaft = {name: ratio * speed / 60.0 for name, ratio in rpm_ratio.items()}

    modes = modal_analysis(system)
    found: list[tuple[str, int, float, int]] = []
    for i, fn in enumerate(modes.frequencies_hz):
        if fn <= 0:
            continue
        for k in orders:
            n_cross = 60.0 * fn / (k * n_pinion)
            if speed[0] <= n_cross <= speed[-1]:
                found.append(("mesh", int(k), n_cross, i))
        for gear, ratio in rpm_ratio.items():
            for k in (1, 2):
                n_cross = 60.0 * fn / (k * ratio)
                if speed[0] <= n_cross <= speed[-1]:
                    found.append((f"shaft {gear}", k, n_cross, i))
    # Excitation of a mesh-order crossing: the RMS mesh force that this mode carries at that order
    # in the steady state there, sqrt(2)·max_m |km_m (V_m·φ) q| with q = φᵀ M X_k.
    excitation = np.zeros(len(found))
    mesh_rows = [j for j, c in enumerate(found) if c[0] == "mesh"]
    if mesh_rows:
        f_mesh = np.array([n_pinion * found[j][2] / 60.0 for j in mesh_rows])
        response = forced_response(system, f_mesh)
        assembly = system.assembly
        for row, j in enumerate(mesh_rows):
            _, k, _, i = found[j]
            if response.displacement_harmonics.shape[1] <= k:
                continue
            shape = modes.shapes[:, i]
            modal = shape @ (assembly.mass_diag * response.displacement_harmonics[row, k])
            forces = assembly.mean_stiffness * (assembly.mesh_vectors @ shape) * modal
            excitation[j] = math.sqrt(2.0) * float(np.abs(forces).max())
    crossings = [
        Crossing(
            source=source,
            order=k,
            speed_rpm=float(n),
            frequency_hz=float(modes.frequencies_hz[i]),
            mode_index=i,
            symmetry=modes.symmetry[i],
            kind=modes.kind[i],
            mesh_energy_fraction=float(modes.mesh_energy_fraction[i].sum()),
            excitation_n=float(x),
        )
        for (source, k, n, i), x in zip(found, excitation, strict=True)
    ]
    crossings.sort(key=lambda c: (-c.excitation_n, c.speed_rpm))
    return CampbellDiagram(
        speed_rpm=speed,
        natural_frequencies_hz=modes.frequencies_hz,
        symmetry=modes.symmetry,
        kind=modes.kind,
        mesh_order_hz=mesh_order,
        shaft_order_hz=shaft,
        crossings=crossings,
    )
