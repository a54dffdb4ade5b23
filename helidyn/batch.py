"""Batch studies: a job spec of many cases, one pure function per case, executors that run them.

A **job spec** names a base system, the cases (an explicit ``cases`` list of
parameter overrides, a full-factorial ``grid`` or a seeded uniform ``random``
design; names from :mod:`helidyn.parameters`) and the ``analyses`` to run on
each case.  It is validated once, at construction; every error is a
:class:`~helidyn.ModelError` whose field names the offending entry
(``grid.helix_angle_deg``, ``cases[3].nope``, ``analyses.sweep.outputs``).

:func:`run_case` is pure and JSON-ready (SI units): a case that cannot be
computed (an invalid combination, a sweep that does not converge) comes back as
``{"status": "failed", "error": "..."}`` instead of raising, so a job goes on.

Executors run chunks of cases and yield them as they complete:
:class:`LocalExecutor` (a process pool sized to the machine) and
:class:`DaskExecutor` (an existing Dask distributed cluster, or a LocalCluster;
``distributed`` is imported only there).  :func:`run_job` drives one of them for
the ``helidyn batch`` command.

Examples
--------
>>> spec = JobSpec.from_dict({"grid": {"asymmetry": [0.0, 0.1], "helix_angle_deg": [20, 30]},
...                           "analyses": {"modes": True}})
>>> spec.total, spec.case(1)
(4, {'asymmetry': 0.0, 'helix_angle_deg': 30})
>>> record = run_case(spec.base, spec.case(1), spec.analyses)
>>> record["status"], round(record["frequencies_hz"][1], 1)
('done', 612.1)
"""

from __future__ import annotations

import contextlib
import csv
import functools
import json
import math
import os
import secrets
import threading
import time
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from typing import IO, Any

import numpy as np

from .errors import HelidynError, ModelError
from .modal import modal_analysis
from .parameters import apply_parameters, check_parameter
from .presets import reference_stage
from .response import MAX_HARMONICS, default_outputs, forced_response, linear_frequencies
from .stability import UNSTABLE_ABOVE as _UNSTABLE_ABOVE
from .stability import floquet_stability
from .system import GearSystem

__all__ = [
    "MAX_CASES",
    "Analyses",
    "BatchExecutor",
    "DaskExecutor",
    "JobSpec",
    "LocalExecutor",
    "RandomDesign",
    "StabilitySpec",
    "SweepSpec",
    "csv_header",
    "csv_row",
    "make_executor",
    "run_case",
    "run_chunk",
    "run_job",
    "write_csv",
]

#: Most cases a job may have unless the caller says otherwise.
MAX_CASES = 100_000

Progress = Callable[[int, int], None]


# --------------------------------------------------------------------------- validation helpers
def _is_number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)


def _number(value: Any, where: str) -> int | float:
    if not _is_number(value):
        raise ModelError(f"{where} must be a finite number, got {value!r}", field=where, value=value)
    result: int | float = value
    return result


def _mapping(value: Any, where: str) -> Mapping[str, Any]:
    if not isinstance(value, Mapping):
        raise ModelError(f"{where} must be an object, got {value!r}", field=where, value=value)
    return value


def _known_keys(data: Mapping[str, Any], allowed: Sequence[str], where: str) -> None:
    for key in data:
        if key not in allowed:
            name = f"{where}.{key}" if where else str(key)
            raise ModelError(f"unknown field {name!r}; fields are {', '.join(allowed)}", field=name, value=key)


def _flag(data: Mapping[str, Any], key: str, default: bool, where: str) -> bool:
    value = data.get(key, default)
    if not isinstance(value, bool):
        raise ModelError(f"{where}.{key} must be true or false, got {value!r}", field=f"{where}.{key}", value=value)
    return value


def _parameter(base: GearSystem, name: Any, where: str) -> str:
    """Check a parameter name; the error names ``where`` (``grid.nope``)."""
    try:
        check_parameter(base, name)
    except ModelError as error:
        raise ModelError(f"{where}: {error}", field=where, value=name) from None
    result: str = name
    return result


def _prefixed(error: ModelError, prefix: str) -> ModelError:
    field_name = f"{prefix}.{error.field}" if error.field else prefix
    return ModelError(f"{prefix}: {error}", field=field_name, value=error.value)


def _frequencies(data: Mapping[str, Any], where: str, defaults: tuple[float, float, int]) -> np.ndarray:
    f_min = data.get("f_min_hz", defaults[0])
    f_max = data.get("f_max_hz", defaults[1])
    n_points = data.get("n_points", defaults[2])
    try:
        return linear_frequencies(f_min, f_max, n_points)
    except ModelError as error:
        raise ModelError(f"{where}.{error}", field=f"{where}.{error.field}", value=error.value) from None


# --------------------------------------------------------------------------- analyses
@dataclass(frozen=True)
class SweepSpec:
    """A harmonic-balance sweep per case: ``n_points`` mesh frequencies from ``f_min_hz`` to ``f_max_hz``."""

    f_min_hz: float = 10.0
    f_max_hz: float = 5000.0
    n_points: int = 200
    outputs: tuple[str, ...] = ()
    harmonics: int | None = None
    #: Keep every case's RMS curves (large); peaks are kept either way.
    curves: bool = False

    @property
    def frequencies_hz(self) -> np.ndarray:
        return linear_frequencies(self.f_min_hz, self.f_max_hz, self.n_points)

    def to_dict(self) -> dict[str, Any]:
        return {
            "f_min_hz": self.f_min_hz,
            "f_max_hz": self.f_max_hz,
            "n_points": self.n_points,
            "outputs": list(self.outputs),
            "harmonics": self.harmonics,
            "curves": self.curves,
        }


@dataclass(frozen=True)
class StabilitySpec:
    """Floquet stability per case over ``n_points`` mesh frequencies × ``ka_ratios`` (ka/km on every mesh)."""

    ka_ratios: tuple[float, ...]
    f_min_hz: float = 100.0
    f_max_hz: float = 10000.0
    n_points: int = 100
    steps_per_period: int = 32

    @property
    def frequencies_hz(self) -> np.ndarray:
        return linear_frequencies(self.f_min_hz, self.f_max_hz, self.n_points)

    def to_dict(self) -> dict[str, Any]:
        return {
            "ka_ratios": list(self.ka_ratios),
            "f_min_hz": self.f_min_hz,
            "f_max_hz": self.f_max_hz,
            "n_points": self.n_points,
            "steps_per_period": self.steps_per_period,
        }


_ANALYSIS_KEYS = ("modes", "sweep", "peaks", "dynamic_factor", "stability")
_SWEEP_KEYS = ("f_min_hz", "f_max_hz", "n_points", "outputs", "harmonics", "curves")
_STABILITY_KEYS = ("ka_ratios", "f_min_hz", "f_max_hz", "n_points", "steps_per_period")


@dataclass(frozen=True)
class Analyses:
    """What to compute per case.

    ``modes``: natural frequencies (Hz).  ``sweep``: a harmonic-balance sweep, reduced to
    ``peaks`` (max RMS per output and its frequency) and ``dynamic_factor`` (max dynamic
    factor per mesh and its frequency), both on by default when there is a sweep.
    ``stability``: the largest Floquet spectral radius over a frequency × ka/km grid.
    """

    modes: bool = True
    sweep: SweepSpec | None = None
    peaks: bool = True
    dynamic_factor: bool = True
    stability: StabilitySpec | None = None

    @classmethod
    def from_dict(cls, data: Mapping[str, Any] | None, base: GearSystem, where: str = "analyses") -> Analyses:
        """Validate ``data`` against ``base`` (its DOF names); errors name ``analyses.<field>``."""
        data = _mapping(data if data is not None else {"modes": True}, where)
        _known_keys(data, _ANALYSIS_KEYS, where)
        modes = _flag(data, "modes", True, where)
        peaks = _flag(data, "peaks", True, where)
        dynamic_factor = _flag(data, "dynamic_factor", True, where)
        sweep = None
        if data.get("sweep") is not None:
            sweep = cls._sweep(_mapping(data["sweep"], f"{where}.sweep"), base, f"{where}.sweep")
            if not (peaks or dynamic_factor or sweep.curves):
                raise ModelError(
                    f"{where}.sweep returns nothing with peaks, dynamic_factor and curves all off",
                    field=f"{where}.sweep",
                    value=None,
                )
        stability = None
        if data.get("stability") is not None:
            stability = cls._stability(_mapping(data["stability"], f"{where}.stability"), f"{where}.stability")
        if not (modes or sweep or stability):
            raise ModelError(
                f"{where} must ask for at least one of modes, sweep, stability", field=where, value=dict(data)
            )
        return cls(modes=modes, sweep=sweep, peaks=peaks, dynamic_factor=dynamic_factor, stability=stability)

    @staticmethod
    def _sweep(data: Mapping[str, Any], base: GearSystem, where: str) -> SweepSpec:
        _known_keys(data, _SWEEP_KEYS, where)
        frequencies = _frequencies(data, where, (10.0, 5000.0, 200))
        outputs = data.get("outputs")
        if outputs is None:
            names = tuple(default_outputs(base))
        else:
            if not isinstance(outputs, (list, tuple)) or not outputs:
                raise ModelError(f"{where}.outputs must be a non-empty list of DOF names", field=f"{where}.outputs")
            for name in outputs:
                try:
                    base.dof_index(name)
                except ModelError as error:
                    raise ModelError(f"{where}.outputs: {error}", field=f"{where}.outputs", value=name) from None
            names = tuple(outputs)
        harmonics = data.get("harmonics")
        if harmonics is not None and (
            isinstance(harmonics, bool) or not isinstance(harmonics, int) or not 1 <= harmonics <= MAX_HARMONICS
        ):
            raise ModelError(
                f"{where}.harmonics must be an integer in [1, {MAX_HARMONICS}], got {harmonics!r}",
                field=f"{where}.harmonics",
                value=harmonics,
            )
        curves = _flag(data, "curves", False, where)
        return SweepSpec(float(frequencies[0]), float(frequencies[-1]), int(frequencies.size), names, harmonics, curves)

    @staticmethod
    def _stability(data: Mapping[str, Any], where: str) -> StabilitySpec:
        _known_keys(data, _STABILITY_KEYS, where)
        ratios = data.get("ka_ratios")
        if (
            not isinstance(ratios, (list, tuple))
            or not ratios
            or not all(_is_number(r) and 0 <= r <= 1 for r in ratios)
        ):
            raise ModelError(
                f"{where}.ka_ratios must be a non-empty list of numbers in [0, 1], got {ratios!r}",
                field=f"{where}.ka_ratios",
                value=ratios,
            )
        frequencies = _frequencies(data, where, (100.0, 10000.0, 100))
        steps = data.get("steps_per_period", 32)
        if isinstance(steps, bool) or not isinstance(steps, int) or not 16 <= steps <= 4096:
            raise ModelError(
                f"{where}.steps_per_period must be an integer from 16 to 4096, got {steps!r}",
                field=f"{where}.steps_per_period",
                value=steps,
            )
        return StabilitySpec(
            tuple(float(r) for r in ratios), float(frequencies[0]), float(frequencies[-1]), int(frequencies.size), steps
        )

    def to_dict(self) -> dict[str, Any]:
        return {
            "modes": self.modes,
            "sweep": self.sweep.to_dict() if self.sweep else None,
            "peaks": self.peaks,
            "dynamic_factor": self.dynamic_factor,
            "stability": self.stability.to_dict() if self.stability else None,
        }


# --------------------------------------------------------------------------- cases
@dataclass(frozen=True)
class RandomDesign:
    """``n`` samples, each parameter uniform in its ``[low, high]`` range, from ``default_rng(seed)``."""

    n: int
    ranges: tuple[tuple[str, float, float], ...]
    seed: int

    @functools.cached_property
    def samples(self) -> np.ndarray:
        """All samples, shape (n, n_parameters), in the order of ``ranges``."""
        rng = np.random.default_rng(self.seed)
        lows = np.array([low for _, low, _ in self.ranges])
        highs = np.array([high for _, _, high in self.ranges])
        return rng.uniform(lows, highs, size=(self.n, len(self.ranges)))

    def to_dict(self) -> dict[str, Any]:
        return {"n": self.n, "seed": self.seed, "ranges": {name: [lo, hi] for name, lo, hi in self.ranges}}


_SPEC_KEYS = ("name", "base", "cases", "grid", "random", "analyses")


@dataclass(frozen=True)
class JobSpec:
    """A validated batch job: a base system, its cases and the analyses per case.

    Build it with :meth:`from_dict` (the JSON form); :meth:`to_dict` gives the
    canonical JSON form (defaults filled in, the random seed fixed), from which
    the same job, case for case, can be rebuilt.
    """

    base: GearSystem
    analyses: Analyses
    cases: tuple[dict[str, int | float], ...] | None = None
    grid: tuple[tuple[str, tuple[int | float, ...]], ...] | None = None
    random: RandomDesign | None = None
    name: str = ""
    _shape: tuple[int, ...] = field(default=(), init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        if self.grid is not None:
            object.__setattr__(self, "_shape", tuple(len(values) for _, values in self.grid))

    # ------------------------------------------------------------------ building
    @classmethod
    def from_dict(cls, data: Mapping[str, Any], max_cases: int | None = MAX_CASES) -> JobSpec:
        """Validate a JSON job spec.

        Parameters
        ----------
        data : mapping
            ``{"name", "base", "cases" | "grid" | "random", "analyses"}``.
        max_cases : int or None
            Most cases allowed (None: no limit; the caller checks :attr:`total`).

        Raises
        ------
        ModelError
            Naming the field: ``base.gears[1].mass_kg``, ``cases[3].nope``, ``grid.helix_angle_deg``,
            ``random.ranges.asymmetry``, ``analyses.sweep.n_points``, ...
        """
        data = _mapping(data, "spec")
        _known_keys(data, _SPEC_KEYS, "")
        name = data.get("name") or ""
        if not isinstance(name, str) or len(name) > 200:
            raise ModelError(f"name must be a string of at most 200 characters, got {name!r}", field="name")
        base_data = data.get("base")
        if base_data is None:
            base = reference_stage()
        elif isinstance(base_data, GearSystem):
            base = base_data
        else:
            try:
                base = GearSystem.from_dict(_mapping(base_data, "base"))
            except ModelError as error:
                raise _prefixed(error, "base") from None
        given = [key for key in ("cases", "grid", "random") if data.get(key) is not None]
        if len(given) != 1:
            raise ModelError(
                "give exactly one of cases (a list of parameter overrides), grid (value lists) or random "
                f"(n, ranges, seed); got {', '.join(given) or 'none'}",
                field="cases",
                value=given,
            )
        cases = grid = random = None
        if given[0] == "cases":
            cases = cls._cases(data["cases"], base)
            total = len(cases)
        elif given[0] == "grid":
            grid = cls._grid(data["grid"], base)
            total = math.prod(len(values) for _, values in grid)
        else:
            random = cls._random(data["random"], base)
            total = random.n
        if max_cases is not None and total > max_cases:
            raise ModelError(
                f"{given[0]}: the job has {total} cases, more than the limit of {max_cases}",
                field=given[0],
                value=total,
            )
        analyses = Analyses.from_dict(data.get("analyses"), base)
        return cls(base=base, analyses=analyses, cases=cases, grid=grid, random=random, name=name)

    @staticmethod
    def _cases(value: Any, base: GearSystem) -> tuple[dict[str, int | float], ...]:
        if not isinstance(value, (list, tuple)) or not value:
            raise ModelError("cases must be a non-empty list of parameter overrides", field="cases", value=None)
        out = []
        for index, item in enumerate(value):
            where = f"cases[{index}]"
            item = _mapping(item, where)
            case: dict[str, int | float] = {}
            for name, number in item.items():
                _parameter(base, name, f"{where}.{name}")
                case[name] = _number(number, f"{where}.{name}")
            out.append(case)
        return tuple(out)

    @staticmethod
    def _grid(value: Any, base: GearSystem) -> tuple[tuple[str, tuple[int | float, ...]], ...]:
        value = _mapping(value, "grid")
        if not value:
            raise ModelError("grid must name at least one parameter", field="grid", value=None)
        out = []
        for name, values in value.items():
            where = f"grid.{name}"
            _parameter(base, name, where)
            if not isinstance(values, (list, tuple)) or not values:
                raise ModelError(f"{where} must be a non-empty list of numbers", field=where, value=values)
            out.append((name, tuple(_number(v, where) for v in values)))
        return tuple(out)

    @staticmethod
    def _random(value: Any, base: GearSystem) -> RandomDesign:
        value = _mapping(value, "random")
        _known_keys(value, ("n", "ranges", "seed"), "random")
        n = value.get("n")
        if isinstance(n, bool) or not isinstance(n, int) or n < 1:
            raise ModelError(f"random.n must be a positive integer, got {n!r}", field="random.n", value=n)
        seed = value.get("seed")
        if seed is None:
            seed = secrets.randbits(63)  # fixed now, so that the canonical spec reproduces the samples
        if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
            raise ModelError(f"random.seed must be an integer >= 0, got {seed!r}", field="random.seed", value=seed)
        ranges_data = _mapping(value.get("ranges"), "random.ranges")
        if not ranges_data:
            raise ModelError("random.ranges must name at least one parameter", field="random.ranges", value=None)
        ranges = []
        for name, bounds in ranges_data.items():
            where = f"random.ranges.{name}"
            _parameter(base, name, where)
            if not isinstance(bounds, (list, tuple)) or len(bounds) != 2:
                raise ModelError(f"{where} must be [low, high], got {bounds!r}", field=where, value=bounds)
            low, high = (float(_number(b, where)) for b in bounds)
            if not low <= high:
                raise ModelError(f"{where}: low {low!r} exceeds high {high!r}", field=where, value=list(bounds))
            ranges.append((name, low, high))
        return RandomDesign(n=n, ranges=tuple(ranges), seed=seed)

    # ------------------------------------------------------------------ the cases
    @property
    def total(self) -> int:
        """Number of cases."""
        if self.cases is not None:
            return len(self.cases)
        if self.grid is not None:
            return math.prod(self._shape)
        assert self.random is not None
        return self.random.n

    @property
    def parameter_names(self) -> tuple[str, ...]:
        """Every parameter some case sets, in order of first appearance."""
        if self.grid is not None:
            return tuple(name for name, _ in self.grid)
        if self.random is not None:
            return tuple(name for name, _, _ in self.random.ranges)
        seen: dict[str, None] = {}
        for case in self.cases or ():
            seen.update(dict.fromkeys(case))
        return tuple(seen)

    def case(self, index: int) -> dict[str, int | float]:
        """The parameter overrides of case ``index`` (0-based; grids vary their last name fastest)."""
        if not 0 <= index < self.total:
            raise ModelError(f"case index must be in [0, {self.total}), got {index!r}", field="index", value=index)
        if self.cases is not None:
            return dict(self.cases[index])
        if self.grid is not None:
            position = np.unravel_index(index, self._shape)
            return {name: values[int(i)] for (name, values), i in zip(self.grid, position, strict=True)}
        assert self.random is not None
        row = self.random.samples[index]
        return {name: float(v) for (name, _, _), v in zip(self.random.ranges, row, strict=True)}

    def iter_cases(self, indices: Iterable[int] | None = None) -> Iterator[tuple[int, dict[str, int | float]]]:
        """``(index, parameters)`` for ``indices`` (default: every case, in order)."""
        for index in range(self.total) if indices is None else indices:
            yield index, self.case(index)

    def values_per_case(self) -> int:
        """Numbers stored per finished case (for result-size limits)."""
        count = len(self.parameter_names)
        if self.analyses.modes:
            count += self.base.n_dof
        sweep = self.analyses.sweep
        if sweep is not None:
            meshes = len(self.base.meshes)
            count += 2 * len(sweep.outputs) * self.analyses.peaks + 2 * meshes * self.analyses.dynamic_factor
            count += sweep.n_points * len(sweep.outputs) * sweep.curves
        if self.analyses.stability is not None:
            count += 5
        return count

    def to_dict(self) -> dict[str, Any]:
        """The canonical JSON form (defaults filled in, the random seed fixed)."""
        data: dict[str, Any] = {"name": self.name, "base": self.base.to_dict()}
        if self.cases is not None:
            data["cases"] = [dict(case) for case in self.cases]
        elif self.grid is not None:
            data["grid"] = {name: list(values) for name, values in self.grid}
        else:
            assert self.random is not None
            data["random"] = self.random.to_dict()
        data["analyses"] = self.analyses.to_dict()
        return data

    def to_json(self) -> str:
        return json.dumps(self.to_dict(), separators=(",", ":"), allow_nan=False)


# --------------------------------------------------------------------------- one case
def _finite(value: float) -> float | None:
    value = float(value)
    return value if math.isfinite(value) else None


def _analyse(system: GearSystem, analyses: Analyses) -> dict[str, Any]:
    out: dict[str, Any] = {}
    sweep = analyses.sweep
    if analyses.modes and sweep is None:
        out["frequencies_hz"] = modal_analysis(system).frequencies_hz.tolist()
    if sweep is not None:
        frequencies = sweep.frequencies_hz
        response = forced_response(system, frequencies, harmonics=sweep.harmonics)
        if analyses.modes:
            # The same numbers as modal_analysis (both from the system's cached elastic modes),
            # without its classification, which the batch record does not keep.
            out["frequencies_hz"] = response.natural_frequencies_hz.tolist()
        peaks: dict[str, Any] = {}
        if analyses.peaks:
            rms = {name: response.rms(name) for name in sweep.outputs}
            best = {name: int(np.argmax(values)) for name, values in rms.items()}
            peaks["rms_m"] = {name: float(rms[name][i]) for name, i in best.items()}
            peaks["frequency_hz"] = {name: float(frequencies[i]) for name, i in best.items()}
        if analyses.dynamic_factor:
            factor = response.dynamic_factor
            top: dict[str, float | None] = {}
            where: dict[str, float | None] = {}
            for i, mesh in enumerate(response.mesh_names):
                column = factor[:, i]
                if np.any(np.isfinite(column)):
                    j = int(np.nanargmax(column))
                    top[mesh], where[mesh] = _finite(column[j]), float(frequencies[j])
                else:  # no static load on that mesh
                    top[mesh] = where[mesh] = None
            peaks["dynamic_factor"] = top
            peaks["dynamic_factor_frequency_hz"] = where
        if peaks:
            out["peaks"] = peaks
        if sweep.curves:
            out["curves"] = {"rms_m": {name: response.rms(name).tolist() for name in sweep.outputs}}
    if analyses.stability is not None:
        spec = analyses.stability
        frequencies = spec.frequencies_hz
        rho = floquet_stability(system, frequencies, spec.ka_ratios, steps_per_period=spec.steps_per_period)
        radius = rho.spectral_radius
        worst_ratio, worst_f = (int(i) for i in np.unravel_index(int(np.argmax(radius)), radius.shape))
        out["stability"] = {
            "max_spectral_radius": float(radius[worst_ratio, worst_f]),
            "frequency_hz": float(frequencies[worst_f]),
            "ka_over_km": float(spec.ka_ratios[worst_ratio]),
            "unstable": bool(radius[worst_ratio, worst_f] > _UNSTABLE_ABOVE),
            "unstable_fraction": float(np.mean(radius > _UNSTABLE_ABOVE)),
        }
    return out


def _empty(analyses: Analyses) -> dict[str, Any]:
    keys = []
    if analyses.modes:
        keys.append("frequencies_hz")
    if analyses.sweep is not None:
        if analyses.peaks or analyses.dynamic_factor:
            keys.append("peaks")
        if analyses.sweep.curves:
            keys.append("curves")
    if analyses.stability is not None:
        keys.append("stability")
    return dict.fromkeys(keys)


def run_case(
    base: GearSystem | Mapping[str, Any],
    parameters: Mapping[str, Any],
    analyses: Analyses | Mapping[str, Any],
) -> dict[str, Any]:
    """Run the analyses on ``base`` with ``parameters`` applied; JSON-ready, SI units.

    Returns ``{"status": "done", "error": None, ...}`` with ``frequencies_hz`` (modes),
    ``peaks`` (``rms_m`` and ``frequency_hz`` per output; ``dynamic_factor`` and
    ``dynamic_factor_frequency_hz`` per mesh), ``curves`` and ``stability`` as asked;
    or ``{"status": "failed", "error": "<message>", ...}`` (the same keys, null) when the
    case cannot be computed.  Never raises for a bad case.
    """
    system = base if isinstance(base, GearSystem) else GearSystem.from_dict(base)
    if not isinstance(analyses, Analyses):
        analyses = Analyses.from_dict(analyses, system)
    try:
        variant = apply_parameters(system, parameters)
        results = _analyse(variant, analyses)
    except HelidynError as error:
        return {"status": "failed", "error": str(error), **_empty(analyses)}
    except Exception as error:  # numerical trouble outside helidyn's checks: record it, keep the job going
        return {"status": "failed", "error": f"{type(error).__name__}: {error}", **_empty(analyses)}
    return {"status": "done", "error": None, **results}


@functools.lru_cache(maxsize=16)
def _parsed(base_json: str, analyses_json: str) -> tuple[GearSystem, Analyses]:
    base = GearSystem.from_dict(json.loads(base_json))
    return base, Analyses.from_dict(json.loads(analyses_json), base)


def run_chunk(
    base_json: str, analyses_json: str, items: Sequence[tuple[int, Mapping[str, Any]]]
) -> list[dict[str, Any]]:
    """Run several cases of one job: ``[{"index", "parameters", "status", "error", ...}]`` in ``items`` order.

    The base system and analyses come as JSON text (cheap to send, parsed once per worker).
    """
    base, analyses = _parsed(base_json, analyses_json)
    return [
        {"index": int(index), "parameters": dict(parameters), **run_case(base, parameters, analyses)}
        for index, parameters in items
    ]


def failed_records(
    items: Sequence[tuple[int, Mapping[str, Any]]], message: str, analyses: Analyses
) -> list[dict[str, Any]]:
    """Failure records for cases that could not be run at all (e.g. their worker kept dying)."""
    return [
        {"index": int(i), "parameters": dict(p), "status": "failed", "error": message, **_empty(analyses)}
        for i, p in items
    ]


# --------------------------------------------------------------------------- CSV
def csv_header(spec: JobSpec) -> list[str]:
    """Column names (units in the names) of the one-row-per-case table."""
    header = ["index", "status", "error", *spec.parameter_names]
    if spec.analyses.modes:
        header += [f"mode_{k + 1}_frequency_hz" for k in range(spec.base.n_dof)]
    sweep = spec.analyses.sweep
    if sweep is not None:
        if spec.analyses.peaks:
            for name in sweep.outputs:
                header += [f"peak_rms_{name}_m", f"peak_frequency_{name}_hz"]
        if spec.analyses.dynamic_factor:
            for mesh in spec.base.mesh_names:
                header += [f"max_dynamic_factor_{mesh}", f"max_dynamic_factor_frequency_{mesh}_hz"]
    if spec.analyses.stability is not None:
        header += [
            "max_spectral_radius",
            "max_spectral_radius_frequency_hz",
            "max_spectral_radius_ka_over_km",
            "unstable",
            "unstable_fraction",
        ]
    return header


def _cell(value: Any) -> str:
    if value is None:
        return ""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value)
    return str(value)


def csv_row(spec: JobSpec, record: Mapping[str, Any]) -> list[str]:
    """One case as cells in :func:`csv_header` order (empty where a value is missing)."""
    parameters = record.get("parameters") or {}
    row = [record.get("index"), record.get("status"), record.get("error")]
    row += [parameters.get(name) for name in spec.parameter_names]
    if spec.analyses.modes:
        frequencies = record.get("frequencies_hz") or []
        row += [frequencies[k] if k < len(frequencies) else None for k in range(spec.base.n_dof)]
    sweep = spec.analyses.sweep
    peaks = record.get("peaks") or {}
    if sweep is not None:
        if spec.analyses.peaks:
            for name in sweep.outputs:
                row += [peaks.get("rms_m", {}).get(name), peaks.get("frequency_hz", {}).get(name)]
        if spec.analyses.dynamic_factor:
            for mesh in spec.base.mesh_names:
                row += [
                    peaks.get("dynamic_factor", {}).get(mesh),
                    peaks.get("dynamic_factor_frequency_hz", {}).get(mesh),
                ]
    if spec.analyses.stability is not None:
        stability = record.get("stability") or {}
        row += [
            stability.get(key)
            for key in ("max_spectral_radius", "frequency_hz", "ka_over_km", "unstable", "unstable_fraction")
        ]
    return [_cell(value) for value in row]


def write_csv(spec: JobSpec, records: Iterable[Mapping[str, Any]], stream: IO[str]) -> int:
    """Write the header and one row per record; returns the number of rows."""
    writer = csv.writer(stream, lineterminator="\n")
    writer.writerow(csv_header(spec))
    count = 0
    for record in records:
        writer.writerow(csv_row(spec, record))
        count += 1
    return count


# --------------------------------------------------------------------------- executors
def _chunks(items: Iterable[tuple[int, dict[str, Any]]], size: int) -> Iterator[list[tuple[int, dict[str, Any]]]]:
    chunk: list[tuple[int, dict[str, Any]]] = []
    for item in items:
        chunk.append(item)
        if len(chunk) >= size:
            yield chunk
            chunk = []
    if chunk:
        yield chunk


def default_chunk_size(total: int, workers: int) -> int:
    """Cases per chunk: about 16 chunks per worker, between 1 and 32 cases."""
    return max(1, min(32, total // max(1, 16 * workers)))


def machine_workers() -> int:
    """The CPUs this process may use."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not on Linux
        return max(1, os.cpu_count() or 1)


class BatchExecutor:
    """Common driver: a bounded window of chunks in flight, results yielded as chunks complete.

    A chunk whose worker is lost is sent again (up to ``max_retries`` times); after that its cases
    are recorded as failed.  Subclasses provide ``capacity``, ``_submit``, ``_wait`` and ``_cancel``.
    """

    max_retries = 3

    @property
    def capacity(self) -> int:
        raise NotImplementedError

    def _submit(self, base_json: str, analyses_json: str, chunk: list[tuple[int, dict[str, Any]]]) -> Any:
        raise NotImplementedError

    def _wait(self, futures: list[Any], timeout: float) -> list[Any]:
        raise NotImplementedError

    def _cancel(self, futures: list[Any]) -> None:
        for future in futures:
            future.cancel()

    def close(self) -> None:
        """Release the workers."""

    def __enter__(self) -> BatchExecutor:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def run(
        self,
        spec: JobSpec,
        indices: Iterable[int] | None = None,
        chunk_size: int | None = None,
        stop: Callable[[], bool] | None = None,
    ) -> Iterator[list[dict[str, Any]]]:
        """Yield lists of case records (:func:`run_chunk`) as their chunks complete, in any order.

        ``indices`` default to every case; ``stop()`` returning True ends the run early
        (chunks in flight are cancelled where possible).
        """
        wanted = list(range(spec.total)) if indices is None else list(indices)
        capacity = max(1, self.capacity)
        size = chunk_size or default_chunk_size(len(wanted), capacity)
        chunks = _chunks(spec.iter_cases(wanted), size)
        base_json = json.dumps(spec.base.to_dict(), separators=(",", ":"))
        analyses_json = json.dumps(spec.analyses.to_dict(), separators=(",", ":"))
        window = 2 * capacity
        pending: dict[Any, tuple[list[tuple[int, dict[str, Any]]], int]] = {}

        def fill() -> None:
            while len(pending) < window:
                chunk = next(chunks, None)
                if chunk is None:
                    return
                pending[self._submit(base_json, analyses_json, chunk)] = (chunk, 0)

        try:
            fill()
            while pending:
                if stop is not None and stop():
                    return
                for future in self._wait(list(pending), 0.25):
                    chunk, attempts = pending.pop(future)
                    try:
                        records: list[dict[str, Any]] = future.result()
                    except Exception as error:  # the worker was lost (or the chunk could not be sent)
                        if stop is not None and stop():
                            return
                        if attempts < self.max_retries:
                            pending[self._submit(base_json, analyses_json, chunk)] = (chunk, attempts + 1)
                            continue
                        message = f"the worker was lost {attempts + 1} times ({type(error).__name__}: {error})"
                        records = failed_records(chunk, message, spec.analyses)
                    yield records
                fill()
        finally:
            if pending:
                self._cancel(list(pending))


# Spawned workers inherit the environment at start: one BLAS thread each (the matrices are tiny,
# and the pool already uses every CPU).  Only names the user has not set are added.
_BLAS_ENV = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "BLIS_NUM_THREADS")
_ENV_LOCK = threading.Lock()


@contextlib.contextmanager
def _single_threaded_blas() -> Iterator[None]:
    with _ENV_LOCK:
        added = [name for name in _BLAS_ENV if name not in os.environ]
        for name in added:
            os.environ[name] = "1"
        try:
            yield
        finally:
            for name in added:
                os.environ.pop(name, None)


def _watch_parent(parent: int) -> None:
    while True:
        time.sleep(1.0)
        if os.getppid() != parent:
            os._exit(0)  # orphaned (the server was killed): stop at once


def _worker_start(parent: int) -> None:
    if parent and hasattr(os, "getppid"):
        threading.Thread(target=_watch_parent, args=(parent,), name="helidyn-parent-watch", daemon=True).start()


def _worker_ready() -> int:
    return os.getpid()


def _terminate_later(processes: list[Any], delay_s: float) -> None:
    time.sleep(delay_s)
    for process in processes:
        with contextlib.suppress(Exception):
            process.terminate()


class LocalExecutor(BatchExecutor):
    """A process pool on this machine (``workers`` processes, default: one per CPU).

    Workers are spawned (not forked, so a threaded server is safe) with one BLAS thread each,
    created on first use and shared by every job; a pool broken by a dying worker is replaced
    and the chunks it held are sent again.
    """

    def __init__(self, workers: int | None = None) -> None:
        if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int) or workers < 1):
            raise ModelError(f"workers must be a positive integer, got {workers!r}", field="workers", value=workers)
        self.workers = workers or machine_workers()
        self._lock = threading.Lock()
        self._pool: Any = None
        self._closed = False

    @property
    def capacity(self) -> int:
        return self.workers

    def _get_pool(self) -> Any:
        import multiprocessing
        from concurrent.futures import ProcessPoolExecutor

        with self._lock:
            if self._closed:
                raise RuntimeError("the executor is closed")
            broken = self._pool is not None and getattr(self._pool, "_broken", False)
            if broken:
                self._pool.shutdown(wait=False, cancel_futures=True)
                self._pool = None
            if self._pool is None:
                with _single_threaded_blas():
                    pool = ProcessPoolExecutor(
                        max_workers=self.workers,
                        mp_context=multiprocessing.get_context("spawn"),
                        initializer=_worker_start,
                        initargs=(os.getpid(),),
                    )
                    # Start every worker now, while the environment is set (they start on demand).
                    for _ in range(self.workers):
                        pool.submit(_worker_ready)
                self._pool = pool
            return self._pool

    def _submit(self, base_json: str, analyses_json: str, chunk: list[tuple[int, dict[str, Any]]]) -> Any:
        from concurrent.futures.process import BrokenProcessPool

        try:
            return self._get_pool().submit(run_chunk, base_json, analyses_json, chunk)
        except BrokenProcessPool:  # broke between the check and the submit: once more on a new pool
            return self._get_pool().submit(run_chunk, base_json, analyses_json, chunk)

    def _wait(self, futures: list[Any], timeout: float) -> list[Any]:
        from concurrent.futures import FIRST_COMPLETED, wait

        done, _ = wait(futures, timeout=timeout, return_when=FIRST_COMPLETED)
        return list(done)

    def close(self) -> None:
        """Stop the workers now (work in progress is lost)."""
        with self._lock:
            self._closed = True
            pool, self._pool = self._pool, None
        if pool is not None:
            processes = list((getattr(pool, "_processes", None) or {}).values())
            pool.shutdown(wait=False, cancel_futures=True)
            # Chunks in progress would otherwise run to their end.  The pool drops its cancelled
            # futures first (at once, in its manager thread); then the workers are terminated.
            threading.Thread(target=_terminate_later, args=(processes, 0.5), daemon=True).start()


class DaskExecutor(BatchExecutor):
    """Chunks sent to a Dask distributed cluster.

    ``scheduler``: the address of an existing scheduler (``tcp://host:port``); without it a
    LocalCluster of ``workers`` single-threaded worker processes is started (and closed with
    the executor).  The workers must be able to import helidyn.  A worker lost mid-job costs
    its chunks a retry: the scheduler moves them to another worker.
    """

    def __init__(
        self, scheduler: str | None = None, workers: int | None = None, connect_timeout_s: float = 10.0
    ) -> None:
        try:
            from distributed import Client, LocalCluster
        except ImportError as error:
            raise ModelError(
                f"the dask executor needs the 'dask' extra (pip install 'helidyn[dask]'): {error}",
                field="executor",
                value="dask",
            ) from None
        self.scheduler = scheduler
        self._cluster: Any = None
        try:
            if scheduler:
                self._client = Client(scheduler, timeout=connect_timeout_s)
            else:
                self._cluster = LocalCluster(
                    n_workers=workers or machine_workers(),
                    threads_per_worker=1,
                    processes=True,
                    dashboard_address=None,
                )
                self._client = Client(self._cluster)
        except OSError as error:
            if self._cluster is not None:
                self._cluster.close()
            raise ModelError(
                f"cannot reach the Dask scheduler at {scheduler!r}: {error}", field="scheduler", value=scheduler
            ) from None

    @property
    def client(self) -> Any:
        return self._client

    @property
    def address(self) -> str:
        """The scheduler's address."""
        address: str = self._client.scheduler.address
        return address

    @property
    def capacity(self) -> int:
        return max(1, sum(self._client.nthreads().values()))

    def _submit(self, base_json: str, analyses_json: str, chunk: list[tuple[int, dict[str, Any]]]) -> Any:
        return self._client.submit(run_chunk, base_json, analyses_json, chunk, pure=False)

    def _wait(self, futures: list[Any], timeout: float) -> list[Any]:
        from distributed import wait

        try:
            done, _ = wait(futures, timeout=timeout, return_when="FIRST_COMPLETED")
        except TimeoutError:
            return []
        return list(done)

    def _cancel(self, futures: list[Any]) -> None:
        with contextlib.suppress(Exception):
            self._client.cancel(futures)

    def close(self) -> None:
        with contextlib.suppress(Exception):
            self._client.close()
        if self._cluster is not None:
            with contextlib.suppress(Exception):
                self._cluster.close()


def make_executor(kind: str = "local", scheduler: str | None = None, workers: int | None = None) -> BatchExecutor:
    """``"local"`` (a process pool) or ``"dask"`` (``scheduler`` address, or a LocalCluster without one)."""
    if kind == "local":
        if scheduler:
            raise ModelError("a scheduler address needs the dask executor", field="scheduler", value=scheduler)
        return LocalExecutor(workers)
    if kind == "dask":
        return DaskExecutor(scheduler, workers)
    raise ModelError(f"executor must be 'local' or 'dask', got {kind!r}", field="executor", value=kind)


# --------------------------------------------------------------------------- a whole job
def run_job(
    spec: JobSpec,
    executor: BatchExecutor | None = None,
    progress: Progress | None = None,
    chunk_size: int | None = None,
) -> list[dict[str, Any]]:
    """Every case of ``spec``, sorted by index (a local executor is made and closed if none is given)."""
    own = executor is None
    runner: BatchExecutor = LocalExecutor() if executor is None else executor
    records: list[dict[str, Any]] = []
    try:
        for chunk in runner.run(spec, chunk_size=chunk_size):
            records.extend(chunk)
            if progress is not None:
                progress(len(records), spec.total)
    finally:
        if own:
            runner.close()
    records.sort(key=lambda record: int(record["index"]))
    return records


def load_spec(path: str, max_cases: int | None = MAX_CASES) -> JobSpec:
    """A job spec from a JSON file (``-`` for standard input)."""
    import sys
    from pathlib import Path

    try:
        text = sys.stdin.read() if path == "-" else Path(path).read_text(encoding="utf-8")
    except OSError as error:
        raise ModelError(f"cannot read job spec {path!r}: {error.strerror}", field="spec", value=path) from None
    try:
        data = json.loads(text)
    except json.JSONDecodeError as error:
        raise ModelError(f"invalid JSON in {path!r}: {error}", field="spec", value=None) from None
    return JobSpec.from_dict(data, max_cases=max_cases)


def run_batch_command(
    spec_path: str,
    out_path: str | None,
    executor: str,
    scheduler: str | None,
    workers: int | None,
    stdout: IO[str],
    stderr: IO[str],
    progress: Progress | None = None,
) -> None:
    """``helidyn batch``: run a job without a server; CSV (or JSON for ``.json``) to ``out_path`` or stdout."""
    spec = load_spec(spec_path)
    kind = "dask" if scheduler and executor == "local" else executor
    started = time.monotonic()
    with make_executor(kind, scheduler, workers) as runner:
        records = run_job(spec, runner, progress=progress)
    elapsed = time.monotonic() - started
    failed = sum(record["status"] == "failed" for record in records)
    if out_path and out_path.lower().endswith(".json"):
        text = json.dumps({"cases": records}, separators=(",", ":"), allow_nan=False) + "\n"
        _write_text(out_path, text)
    elif out_path:
        import io

        buffer = io.StringIO()
        write_csv(spec, records, buffer)
        _write_text(out_path, buffer.getvalue())
    else:
        write_csv(spec, records, stdout)
    rate = len(records) / elapsed if elapsed > 0 else math.inf
    stderr.write(
        f"batch: {len(records)} cases ({len(records) - failed} done, {failed} failed) in {elapsed:.1f} s "
        f"({rate:.1f} cases/s, {kind} executor)" + (f"; wrote {out_path}" if out_path else "") + "\n"
    )


def _write_text(path: str, text: str) -> None:
    try:
        with open(path, "w", encoding="utf-8", newline="") as handle:
            handle.write(text)
    except OSError as error:
        raise ModelError(f"cannot write {path!r}: {error.strerror}", field="out", value=path) from None
