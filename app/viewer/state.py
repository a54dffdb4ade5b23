"""What the viewer shows: the chosen stage, view and display settings (no viser here).

The library does the physics (modes, harmonic-balance steady state); this module only picks
results and turns them into animation frames (:mod:`.poses`).
"""

from __future__ import annotations

import math
import threading
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

import helidyn
from helidyn import GearSystem, ModalResult, ModelError

from . import poses
from .geometry import StageGeometry, stage_geometry

__all__ = ["DisplaySettings", "Shown", "ViewerModel", "compute_shown", "loaded"]

DEFAULT_F_MESH_HZ = 2160.0
DEFAULT_MODE_INDEX = 1
MAX_F_MESH_HZ = 1.0e6


@dataclass(frozen=True)
class DisplaySettings:
    amplitude: float = 0.1
    speed: float = 0.5
    playing: bool = True
    colour_by: str = "class"
    trails: bool = False

    def validated(self) -> DisplaySettings:
        if not 0.0 <= self.amplitude <= 0.5:
            raise ModelError(
                f"amplitude must be in [0, 0.5], got {self.amplitude!r}", field="amplitude", value=self.amplitude
            )
        if not 0.05 <= self.speed <= 5.0:
            raise ModelError(f"speed must be in [0.05, 5], got {self.speed!r}", field="speed", value=self.speed)
        if self.colour_by not in ("class", "energy"):
            raise ModelError(
                f"colour_by must be 'class' or 'energy', got {self.colour_by!r}",
                field="colour_by",
                value=self.colour_by,
            )
        return self


@dataclass(frozen=True, eq=False)
class Shown:
    """One picture: a stage, its geometry and one loop of displacement frames."""

    view: str
    base_system: GearSystem  # as chosen, before the asymmetry
    system: GearSystem  # with the asymmetry
    asymmetry: float | None
    geometry: StageGeometry
    modes: ModalResult
    frames: np.ndarray  # (n_frames, n_dof)
    mode_index: int | None = None
    f_mesh_hz: float | None = None
    peak_m: float = 0.0

    @property
    def base_radii_m(self) -> list[float]:
        return [g.base_radius_m for g in self.geometry.gears]

    @property
    def frequency_hz(self) -> float | None:
        return None if self.mode_index is None else float(self.modes.frequencies_hz[self.mode_index])

    @property
    def symmetry(self) -> str | None:
        return None if self.mode_index is None else self.modes.symmetry[self.mode_index]

    @property
    def kind(self) -> str | None:
        return None if self.mode_index is None else self.modes.kind[self.mode_index]

    @property
    def energy_by_gear(self) -> np.ndarray | None:
        if self.mode_index is None:
            return None
        return np.asarray(self.modes.kinetic_energy_by_gear[self.mode_index])

    def scale(self, amplitude: float) -> float:
        return poses.display_scale(self.frames, amplitude, self.geometry.max_base_radius_m)

    def short_label(self) -> str:
        if self.view == "mode":
            cls = f" · Type {self.symmetry}" if self.symmetry else ""
            return f"mode {self.mode_index} · {self.frequency_hz:.1f} Hz{cls}"
        return f"operating · {self.f_mesh_hz:g} Hz" + ("" if self.asymmetry is None else f" · e = {self.asymmetry:g}")

    def label(self) -> str:
        if self.view == "mode":
            assert self.mode_index is not None
            i = self.mode_index
            cls = f"Type {self.symmetry}" if self.symmetry else "no class"
            dofs = ", ".join(self.modes.dominant_dofs(i))
            return f"mode {i}: {self.modes.frequencies_hz[i]:.1f} Hz, {cls}, {self.kind} ({dofs})"
        asym = "" if self.asymmetry is None else f", asymmetry {self.asymmetry:g}"
        return f"operating shape at {self.f_mesh_hz:g} Hz{asym}: peak {self.peak_m * 1e6:.3g} µm"


def loaded(base_system: GearSystem, asymmetry: float | None) -> GearSystem:
    """The stage with its torque asymmetry (the library validates it)."""
    return base_system if asymmetry is None else base_system.with_asymmetry(asymmetry)


def compute_shown(
    base_system: GearSystem,
    view: str = "mode",
    mode_index: int | None = None,
    f_mesh_hz: float | None = None,
    asymmetry: float | None = None,
    modes: ModalResult | None = None,
) -> Shown:
    """Ask the library for what ``view`` needs and build its animation loop."""
    system = loaded(base_system, asymmetry)
    modes = modes if modes is not None else helidyn.modal_analysis(system)
    geometry = stage_geometry(system)
    if view == "mode":
        index = min(DEFAULT_MODE_INDEX, modes.n_modes - 1) if mode_index is None else mode_index
        if isinstance(index, bool) or not isinstance(index, int) or not 0 <= index < modes.n_modes:
            raise ModelError(
                f"mode_index must be an integer from 0 to {modes.n_modes - 1}, got {mode_index!r}",
                field="mode_index",
                value=mode_index,
            )
        frames = poses.mode_frames(modes.shapes[:, index])
        return Shown("mode", base_system, system, asymmetry, geometry, modes, frames, mode_index=index)
    if view != "operating":
        raise ModelError(f"view must be 'mode' or 'operating', got {view!r}", field="view", value=view)
    f = DEFAULT_F_MESH_HZ if f_mesh_hz is None else f_mesh_hz
    if isinstance(f, bool) or not isinstance(f, (int, float)) or not math.isfinite(f) or not 0 < f <= MAX_F_MESH_HZ:
        raise ModelError(
            f"f_mesh_hz must be in (0, {MAX_F_MESH_HZ:g}] Hz, got {f_mesh_hz!r}", field="f_mesh_hz", value=f
        )
    f = float(f)
    t = np.arange(poses.FRAMES_PER_CYCLE) / (poses.FRAMES_PER_CYCLE * f)
    history = helidyn.forced_response(system, [f]).time_history(f, t)
    frames = poses.operating_frames(history.displacement_m)
    peak = float(np.max(np.abs(frames), initial=0.0))
    return Shown("operating", base_system, system, asymmetry, geometry, modes, frames, f_mesh_hz=f, peak_m=peak)


@dataclass
class ViewerModel:
    """The current picture and display settings; thread-safe; listeners hear of every change."""

    shown: Shown
    settings: DisplaySettings = field(default_factory=DisplaySettings)
    listeners: list[Any] = field(default_factory=list)
    lock: threading.RLock = field(default_factory=threading.RLock)
    live: bool = False
    clients: int = 0
    _modes_cache: dict[GearSystem, ModalResult] = field(default_factory=dict)

    @classmethod
    def default(cls) -> ViewerModel:
        return cls(compute_shown(helidyn.reference_stage()))

    def modes_of(self, system: GearSystem) -> ModalResult:
        with self.lock:
            cached = self._modes_cache.get(system)
        if cached is None:
            cached = helidyn.modal_analysis(system)
            with self.lock:
                if len(self._modes_cache) > 8:
                    self._modes_cache.clear()
                self._modes_cache[system] = cached
        return cached

    def show(
        self,
        base_system: GearSystem,
        view: str,
        mode_index: int | None = None,
        f_mesh_hz: float | None = None,
        asymmetry: float | None = None,
        **settings: Any,
    ) -> dict[str, Any]:
        """Compute and show a picture (and change display settings); answers :meth:`describe`."""
        new_settings = self._settings_with(**settings)
        modes = self.modes_of(loaded(base_system, asymmetry))
        shown = compute_shown(base_system, view, mode_index, f_mesh_hz, asymmetry, modes=modes)
        with self.lock:
            old = self.shown
            self.shown = shown
            self.settings = new_settings
        self._notify(old is not shown)
        return self.describe()

    def change_settings(self, **settings: Any) -> dict[str, Any]:
        new_settings = self._settings_with(**settings)
        with self.lock:
            self.settings = new_settings
        self._notify(False)
        return self.describe()

    def _settings_with(self, **settings: Any) -> DisplaySettings:
        changes = {key: value for key, value in settings.items() if value is not None}
        with self.lock:
            current = self.settings
        return replace(current, **changes).validated()

    def _notify(self, picture_changed: bool) -> None:
        for listener in list(self.listeners):
            listener(picture_changed)

    def describe(self) -> dict[str, Any]:
        with self.lock:
            shown, settings, live, clients = self.shown, self.settings, self.live, self.clients
        energy = shown.energy_by_gear
        scale = shown.scale(settings.amplitude)
        modes = shown.modes
        return {
            "live": live,
            "clients": clients,
            "view": shown.view,
            "system_name": shown.system.name,
            "gear_names": list(shown.system.gear_names),
            "asymmetry": shown.asymmetry,
            "mode_index": shown.mode_index,
            "frequency_hz": shown.frequency_hz,
            "symmetry": shown.symmetry,
            "kind": shown.kind,
            "f_mesh_hz": shown.f_mesh_hz,
            "peak_displacement_m": shown.peak_m if shown.view == "operating" else None,
            "magnification": scale,
            "amplitude": settings.amplitude,
            "speed": settings.speed,
            "playing": settings.playing,
            "colour_by": settings.colour_by,
            "trails": settings.trails,
            "energy_by_gear": None
            if energy is None
            else dict(zip(shown.system.gear_names, energy.tolist(), strict=True)),
            "label": shown.label(),
            "modes": [
                {
                    "index": i,
                    "frequency_hz": float(modes.frequencies_hz[i]),
                    "symmetry": modes.symmetry[i],
                    "kind": modes.kind[i],
                }
                for i in range(modes.n_modes)
            ],
        }
