"""The viser scene: gear meshes, GUI controls and the 30 frames/s update loop.

The scene follows a :class:`~.state.ViewerModel`: the REST endpoint and the GUI both change the
model, and the model's listeners (here) redraw.  Poses come from :mod:`.poses`.
"""

from __future__ import annotations

import logging
import math
import threading
import time
from typing import Any

import numpy as np
import viser

from . import poses
from .geometry import GearGeometry, StageGeometry, annulus_mesh, gear_mesh
from .state import Shown, ViewerModel

__all__ = ["CLASS_COLOURS", "FPS", "ViewerScene"]

logger = logging.getLogger("helidyn.viewer")

FPS = 30.0
#: Gear colours: Type A, Type B, and gears of modes without a class / operating shapes.
CLASS_COLOURS: dict[str | None, tuple[int, int, int]] = {
    "A": (232, 122, 30),
    "B": (36, 110, 214),
    None: (176, 138, 48),
}
OPERATING_COLOURS = {
    "output": (176, 138, 48),
    "input": (70, 128, 160),
    "idler": (120, 140, 90),
    "free": (150, 150, 150),
}
STEEL = (158, 163, 170)
HOUSING = (110, 116, 126)
TRAIL = (200, 20, 60)
#: Shadows cost much in software WebGL and the default lights cast none here.
NO_SHADOWS: dict[str, Any] = {"cast_shadow": False, "receive_shadow": False}
_VIEW_LABELS = {"mode": "mode shape", "operating": "operating shape"}
_COLOUR_LABELS = {"class": "Type A / B", "energy": "modal energy"}


def _energy_colour(share: float) -> tuple[int, int, int]:
    """Blue (no energy) → yellow → red (all of it)."""
    stops = np.array([[60, 90, 200], [240, 200, 40], [220, 40, 30]], dtype=float)
    x = min(max(share, 0.0), 1.0) * 2
    k = min(int(x), 1)
    c = stops[k] + (x - k) * (stops[k + 1] - stops[k])
    return (int(c[0]), int(c[1]), int(c[2]))


def _set(handle: Any, value: Any) -> None:
    """Assign a GUI handle's value (viser's setter; typed read-only for mypy)."""
    handle.value = value


def _lighter(colour: tuple[int, int, int], amount: float) -> tuple[int, int, int]:
    return (
        int(colour[0] + (255 - colour[0]) * amount),
        int(colour[1] + (255 - colour[1]) * amount),
        int(colour[2] + (255 - colour[2]) * amount),
    )


def gear_colours(shown: Shown, colour_by: str) -> list[tuple[int, int, int]]:
    """The colour of each gear (in system order) for a picture and a colour scheme."""
    gears = shown.geometry.gears
    if shown.view == "mode" and colour_by == "energy":
        energy = shown.energy_by_gear
        assert energy is not None
        top = float(energy.max()) or 1.0
        return [_energy_colour(float(e) / top) for e in energy]
    if shown.view == "mode":
        base = CLASS_COLOURS.get(shown.symmetry, CLASS_COLOURS[None])
        return [base if g.role == "output" else _lighter(base, 0.18) for g in gears]
    return [OPERATING_COLOURS[g.role] for g in gears]


CAMERA_FOV = math.radians(45.0)
#: Viewing direction (from the stage towards the camera): oblique, from the front and above.
CAMERA_DIRECTION = np.array([0.6, -1.95, 1.6]) / np.linalg.norm([0.6, -1.95, 1.6])
#: Below this page width viser puts its panel over the lower part of the page.
NARROW_PX = 576


def camera_pose(extent_m: float, width_px: int = 0, height_px: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """Where the camera looks and stands to show a stage of radius ``extent_m``.

    On narrow pages it stands further back and looks below the stage, so that the stage sits in
    the upper part of the page, clear of the panel.
    """
    distance = 2.85 * extent_m
    look_at = np.zeros(3)
    if 0 < width_px < NARROW_PX:
        distance *= 1.8
        forward = -CAMERA_DIRECTION
        right = np.cross(forward, [0.0, 0.0, 1.0])
        right /= np.linalg.norm(right)
        screen_up = np.cross(right, forward)
        half_height = distance * math.tan(CAMERA_FOV / 2)
        look_at = look_at - 0.45 * half_height * screen_up
    return look_at, look_at + distance * CAMERA_DIRECTION


class ViewerScene:
    """Draws a :class:`ViewerModel` in a viser server and animates it in a thread of its own."""

    def __init__(self, server: viser.ViserServer, model: ViewerModel) -> None:
        self.server = server
        self.model = model
        self._geometry: StageGeometry | None = None
        self._frames: list[viser.FrameHandle] = []
        self._bodies: list[viser.MeshHandle] = []
        self._root: Any = None
        self._trails: Any = None
        self._phase = 0.0
        self._dirty = threading.Event()
        self._stop = threading.Event()
        self._local = threading.local()
        self._draw_lock = threading.RLock()
        self.frames_sent = 0
        self.cpu_s = 0.0
        self.wall_s = 0.0

        server.gui.configure_theme(show_logo=False, show_share_button=False, control_width="small")
        server.scene.configure_environment_map(hdri=None)
        server.scene.configure_default_lights(enabled=True, cast_shadow=False)
        server.scene.add_light_hemisphere("/light/sky", sky_color=(255, 255, 255), ground_color=(90, 90, 100))
        server.scene.world_axes.visible = False
        self._build_gui()
        server.on_client_connect(self._client_connected)
        server.on_client_disconnect(self._client_changed)
        model.listeners.append(self._model_changed)
        self._redraw(picture_changed=True)
        self._thread = threading.Thread(target=self._loop, name="helidyn-viewer-loop", daemon=True)
        self._thread.start()

    # ------------------------------------------------------------------ lifecycle
    def close(self) -> None:
        self._stop.set()
        self._thread.join(timeout=5)
        if self._model_changed in self.model.listeners:
            self.model.listeners.remove(self._model_changed)

    def _client_connected(self, client: Any) -> None:
        self._client_changed(client)
        geometry = self._geometry
        if geometry is not None:
            self._frame(client, geometry)

    def _client_changed(self, _: Any) -> None:
        with self.model.lock:
            self.model.clients = len(self.server.get_clients())
        self._dirty.set()

    # ------------------------------------------------------------------ GUI
    def _build_gui(self) -> None:
        gui = self.server.gui
        # Compact: a one-line caption and two folders, closed at first (narrow pages put the
        # panel over the lower part of the view).
        self._caption = gui.add_markdown("")
        with gui.add_folder("Show", expand_by_default=False):
            self._details = gui.add_markdown("")
            self._view = gui.add_dropdown("View", options=tuple(_VIEW_LABELS.values()), initial_value="mode shape")
            self._mode = gui.add_dropdown("Mode", options=("-",))
            self._f_mesh = gui.add_number("Mesh freq. (Hz)", initial_value=2160.0, min=1.0, max=50000.0, step=10.0)
            self._asymmetry = gui.add_slider("Asymmetry", min=0.0, max=1.0, step=0.01, initial_value=0.0)
        with gui.add_folder("Display", expand_by_default=False):
            self._playing = gui.add_checkbox("Play", initial_value=True)
            self._amplitude = gui.add_slider("Amplitude", min=0.0, max=0.5, step=0.01, initial_value=0.1)
            self._speed = gui.add_slider("Speed (cycles/s)", min=0.05, max=3.0, step=0.05, initial_value=0.5)
            self._colour = gui.add_dropdown("Colour", options=tuple(_COLOUR_LABELS.values()))
            self._trail_box = gui.add_checkbox("Trails", initial_value=False)
            self._legend = gui.add_markdown("")

        picture: list[Any] = [self._view, self._mode, self._f_mesh, self._asymmetry]
        display: list[Any] = [self._playing, self._amplitude, self._speed, self._colour, self._trail_box]
        for handle in picture:
            handle.on_update(self._on_picture_input)
        for handle in display:
            handle.on_update(self._on_setting_input)

    def _syncing(self) -> bool:
        return bool(getattr(self._local, "syncing", False))

    def _mode_labels(self, shown: Shown) -> list[str]:
        modes = shown.modes
        return [
            f"{i}: {modes.frequencies_hz[i]:.1f} Hz {modes.symmetry[i] or ''} {modes.kind[i]}".replace("  ", " ")
            for i in range(modes.n_modes)
        ]

    def _on_picture_input(self, _: Any) -> None:
        if self._syncing():
            return
        shown = self.model.shown
        view = "operating" if self._view.value == _VIEW_LABELS["operating"] else "mode"
        labels = self._mode_labels(shown)
        mode_index = labels.index(self._mode.value) if self._mode.value in labels else None
        asymmetry = None
        if len(shown.base_system.input_gears) == 2:
            asymmetry = float(self._asymmetry.value) or None
        try:
            self.model.show(
                shown.base_system,
                view,
                mode_index=mode_index,
                f_mesh_hz=float(self._f_mesh.value),
                asymmetry=asymmetry,
            )
        except Exception as error:  # a bad value typed in the GUI: say so, keep the picture
            self._legend.content = f"**Not shown:** {error}"

    def _on_setting_input(self, _: Any) -> None:
        if self._syncing():
            return
        colour_by = "energy" if self._colour.value == _COLOUR_LABELS["energy"] else "class"
        self.model.change_settings(
            playing=bool(self._playing.value),
            amplitude=float(self._amplitude.value),
            speed=float(self._speed.value),
            colour_by=colour_by,
            trails=bool(self._trail_box.value),
        )

    def _sync_gui(self, shown: Shown) -> None:
        settings = self.model.settings
        self._local.syncing = True
        try:
            labels = self._mode_labels(shown)
            if tuple(self._mode.options) != tuple(labels):
                self._mode.options = labels
            if shown.mode_index is not None:
                _set(self._mode, labels[shown.mode_index])
            _set(self._view, _VIEW_LABELS[shown.view])
            if shown.f_mesh_hz is not None:
                _set(self._f_mesh, shown.f_mesh_hz)
            two_inputs = len(shown.base_system.input_gears) == 2
            self._asymmetry.disabled = not two_inputs
            _set(self._asymmetry, shown.asymmetry or 0.0)
            self._mode.disabled = shown.view != "mode"
            self._f_mesh.disabled = shown.view != "operating"
            _set(self._playing, settings.playing)
            _set(self._amplitude, settings.amplitude)
            _set(self._speed, settings.speed)
            _set(self._colour, _COLOUR_LABELS[settings.colour_by])
            _set(self._trail_box, settings.trails)
        finally:
            self._local.syncing = False
        self._caption.content = f"**{shown.system.name}** · {shown.short_label()}"
        self._details.content = shown.label()
        if shown.view == "mode" and settings.colour_by == "energy":
            legend = "Colour: kinetic energy share (blue low, red high)."
        elif shown.view == "mode":
            legend = "Colour: orange Type A (antisymmetric), blue Type B (symmetric)."
        else:
            legend = "Operating deflection about the mean over one mesh period (slow motion)."
        self._legend.content = f"{legend} Displacements × {shown.scale(settings.amplitude):.3g}."

    # ------------------------------------------------------------------ drawing
    def _model_changed(self, picture_changed: bool) -> None:
        self._redraw(picture_changed)

    def _redraw(self, picture_changed: bool) -> None:
        with self._draw_lock:
            shown = self.model.shown
            settings = self.model.settings
            with self.server.atomic():
                if shown.geometry != self._geometry:
                    self._build_stage(shown.geometry)
                for body, colour in zip(self._bodies, gear_colours(shown, settings.colour_by), strict=True):
                    body.color = colour
                self._draw_trails(shown, settings.trails, settings.amplitude)
            if picture_changed:
                self._phase = 0.0
            self._sync_gui(shown)
        self._dirty.set()

    def _build_stage(self, geometry: StageGeometry) -> None:
        scene = self.server.scene
        if self._root is not None:
            self._root.remove()  # and everything under it
        self._frames, self._bodies, self._trails = [], [], None
        self._root = scene.add_frame("/stage", show_axes=False)
        for gear in geometry.gears:
            frame = scene.add_frame(f"/stage/gear-{gear.name}", show_axes=False, position=gear.centre_m)
            vertices, faces = gear_mesh(gear)
            body = scene.add_mesh_simple(f"/stage/gear-{gear.name}/body", vertices, faces, color=STEEL, **NO_SHADOWS)
            shaft_length = gear.face_width_m + 2 * self._bearing_offset(gear) + 0.02
            shaft_v, shaft_f = annulus_mesh(gear.shaft_radius_m, 0.0, shaft_length, segments=40)
            scene.add_mesh_simple(f"/stage/gear-{gear.name}/shaft", shaft_v, shaft_f, color=STEEL, **NO_SHADOWS)
            self._frames.append(frame)
            self._bodies.append(body)
            # Bearings: fixed housings at both ends of the shaft (they do not move with the gear).
            ring_v, ring_f = annulus_mesh(1.7 * gear.shaft_radius_m, 1.02 * gear.shaft_radius_m, 0.018, segments=40)
            for side in (-1, 1):
                z = side * self._bearing_offset(gear)
                scene.add_mesh_simple(
                    f"/stage/bearing-{gear.name}-{'front' if side > 0 else 'back'}",
                    ring_v,
                    ring_f,
                    color=HOUSING,
                    position=(gear.centre_m[0], gear.centre_m[1], z),
                    **NO_SHADOWS,
                )
        # A floor under the stage, for depth.
        low = -max(self._bearing_offset(g) for g in geometry.gears) - 0.04
        size = 2.6 * geometry.extent_m
        scene.add_grid(
            "/stage/floor",
            width=size,
            height=size,
            cell_size=size / 13,
            section_size=size / 2.6,
            plane="xy",
            position=(0.0, 0.0, low),
            cell_color=(228, 230, 235),
            section_color=(208, 212, 220),
            shadow_opacity=0.0,
        )
        camera = self.server.initial_camera
        look_at, position = camera_pose(geometry.extent_m)
        camera.look_at = look_at
        camera.position = position
        camera.up = (0.0, 0.0, 1.0)
        camera.fov = CAMERA_FOV
        self._geometry = geometry
        for client in self.server.get_clients().values():
            self._frame(client, geometry)

    @staticmethod
    def _frame(client: Any, geometry: StageGeometry) -> None:
        """Point a browser's camera at the stage, for the size of its page."""
        camera = client.camera
        look_at, position = camera_pose(geometry.extent_m, camera.image_width, camera.image_height)
        camera.position = position  # (moves the look-at point along)
        camera.look_at = look_at

    @staticmethod
    def _bearing_offset(gear: GearGeometry) -> float:
        return gear.face_width_m / 2 + 0.03

    def _draw_trails(self, shown: Shown, on: bool, amplitude: float) -> None:
        if self._trails is not None:
            self._trails.remove()
            self._trails = None
        if not on:
            return
        gears = shown.geometry.gears
        # The centre of the front face and four points on its tip circle.
        angles = np.arange(4) * math.pi / 2 + math.pi / 4
        local = np.array(
            [
                [[0.0, 0.0, g.face_width_m / 2 + 0.002]]
                + [
                    [g.tip_radius_m * math.cos(a), g.tip_radius_m * math.sin(a), g.face_width_m / 2 + 0.002]
                    for a in angles
                ]
                for g in gears
            ]
        )
        centres = np.array([g.centre_m for g in gears])
        paths = poses.trace_points(shown.frames, shown.base_radii_m, centres, local, shown.scale(amplitude))
        start = paths.reshape(paths.shape[0], -1, 3)
        end = np.roll(start, -1, axis=0)
        segments = np.stack([start, end], axis=2).reshape(-1, 2, 3)
        self._trails = self.server.scene.add_line_segments(
            "/stage/trails", segments.astype(np.float32), colors=TRAIL, thickness=2.5, thickness_units="screen"
        )

    # ------------------------------------------------------------------ animation
    def pose_now(self) -> tuple[np.ndarray, np.ndarray]:
        """Translations and rotations of the gears at the current point of the loop."""
        shown = self.model.shown
        q = poses.frame_at(shown.frames, self._phase)
        return poses.gear_poses(q, shown.base_radii_m, shown.scale(self.model.settings.amplitude))

    def _loop(self) -> None:
        period = 1.0 / FPS
        started_cpu = time.thread_time()
        started_wall = time.monotonic()
        next_tick = started_wall
        last = started_wall
        while not self._stop.is_set():
            now = time.monotonic()
            settings = self.model.settings
            if settings.playing:
                self._phase = (self._phase + (now - last) * settings.speed) % 1.0
            last = now
            if (settings.playing or self._dirty.is_set()) and self.model.clients > 0:
                self._dirty.clear()
                try:
                    self._send_pose()
                except Exception:  # keep animating whatever one frame did
                    logger.exception("viewer: a frame failed")
            self.cpu_s = time.thread_time() - started_cpu
            self.wall_s = time.monotonic() - started_wall
            next_tick += period
            delay = next_tick - time.monotonic()
            if delay < -period:  # fell behind (a slow moment): do not try to catch up
                next_tick = time.monotonic()
                delay = 0.0
            self._stop.wait(max(delay, 0.0))

    def _send_pose(self) -> None:
        with self._draw_lock:
            translation, wxyz = self.pose_now()
            geometry = self._geometry
            assert geometry is not None
            with self.server.atomic():
                for frame, gear, t, q in zip(self._frames, geometry.gears, translation, wxyz, strict=True):
                    frame.position = (gear.centre_m[0] + t[0], gear.centre_m[1] + t[1], gear.centre_m[2] + t[2])
                    frame.wxyz = (float(q[0]), float(q[1]), float(q[2]), float(q[3]))
            self.frames_sent += 1
