"""Drawable geometry of a gear stage: helical gears with involute teeth, shafts, bearings.

Drawing only: nothing here enters the dynamics (:mod:`helidyn` never uses it).

Placement convention
--------------------
Gear axes are parallel to the global z axis; every gear's mid-face lies in z = 0.  In the model
(``helidyn.assembly.mesh_vector``) the line of action of a mesh at angle ψ points along
``n = (−sin ψ, cos ψ)`` in x-y, so the line of centres is perpendicular to it, along
``±(cos ψ, sin ψ)``.  The sign follows from the rotational terms of the mesh vector (``u = r·θz``
about +z enters δ with −cos β for both gears): they match the motion of the contact point only if
the **driver sits at** ``driven centre − a·(cos ψ, sin ψ)``, with ``a = r_p,driver + r_p,driven``.
So in the reference stage pinion 1 (ψ = 0°) is at −x of output gear 2 and pinion 3 (ψ = 180°) at
+x; the three-pinion preset puts its pinions at −(cos ψ, sin ψ)·a for ψ = 0°, 120°, 240°.  The
first gear of each train sits at the origin (trains after the first are set side by side along x).

The tilt terms of the mesh vector then fix the hands: the tooth normal is
``(n·cos β, −sin β)``, which is normal to the tooth of a driver whose teeth advance
counter-clockwise with z (right hand) and of a driven gear whose teeth advance clockwise (left
hand).  Gears that are driven in any mesh are drawn left-handed, the others right-handed.

Teeth
-----
Pitch radius ``r_p = r_b / cos α_t`` with the transverse pressure angle
``α_t = atan(tan α_n / cos β)`` (α_n = ``system.pressure_angle_deg``); transverse module
``2 r_p / z``, normal module ``m_n = m_t cos β``; addendum ``m_n``, dedendum ``1.25 m_n``.  The
flanks are involutes of the base circle (radial below it).  Without ``Gear.teeth`` the count is
the one that gives a 3 mm normal module (12..200 teeth); without ``face_width_m`` the face is
40 mm wide.  Teeth of meshing gears interlock at the pitch point in the mid-face.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from helidyn import GearSystem

__all__ = [
    "DEFAULT_FACE_WIDTH_M",
    "DEFAULT_NORMAL_MODULE_M",
    "GearGeometry",
    "StageGeometry",
    "annulus_mesh",
    "gear_mesh",
    "stage_geometry",
    "tooth_outline",
    "transverse_pressure_angle",
]

DEFAULT_FACE_WIDTH_M = 0.04
DEFAULT_NORMAL_MODULE_M = 0.003
MIN_TEETH, MAX_TEETH = 12, 200
#: Circular backlash as a fraction of the transverse pitch (keeps drawn teeth from touching).
BACKLASH = 0.04


def transverse_pressure_angle(pressure_angle_deg: float, helix_angle_deg: float) -> float:
    """α_t = atan(tan α_n / cos β), radians."""
    return math.atan(math.tan(math.radians(pressure_angle_deg)) / math.cos(math.radians(helix_angle_deg)))


def _involute(alpha: np.ndarray | float) -> np.ndarray:
    return np.tan(alpha) - alpha


@dataclass(frozen=True)
class GearGeometry:
    """One drawn gear: its size, teeth, hand and place."""

    name: str
    teeth: int
    base_radius_m: float
    pitch_radius_m: float
    tip_radius_m: float
    root_radius_m: float
    face_width_m: float
    helix_angle_deg: float
    transverse_pressure_angle_rad: float
    hand: int  # +1: right hand (teeth advance counter-clockwise with z), -1: left hand
    centre_m: tuple[float, float, float]
    phase_rad: float  # angle of a tooth's centre line in the mid-face
    role: str  # "output", "input", "idler" or "free"

    @property
    def normal_module_m(self) -> float:
        return 2 * self.pitch_radius_m / self.teeth * math.cos(math.radians(self.helix_angle_deg))

    @property
    def twist_rad(self) -> float:
        """Turn of the teeth from the back face (z = −b/2) to the front face (z = +b/2), signed by hand."""
        return self.hand * self.face_width_m * math.tan(math.radians(self.helix_angle_deg)) / self.pitch_radius_m

    @property
    def shaft_radius_m(self) -> float:
        return 0.2 * self.pitch_radius_m

    @property
    def hub_radius_m(self) -> float:
        """Inner radius of the gear body (the shaft's radius)."""
        return self.shaft_radius_m


@dataclass(frozen=True)
class StageGeometry:
    """All gears of a stage, in the order of ``system.gears``."""

    gears: tuple[GearGeometry, ...]

    def gear(self, name: str) -> GearGeometry:
        for gear in self.gears:
            if gear.name == name:
                return gear
        raise KeyError(name)

    @property
    def extent_m(self) -> float:
        """Radius of a circle about the origin (in x-y) holding every gear."""
        return max(math.hypot(g.centre_m[0], g.centre_m[1]) + g.tip_radius_m for g in self.gears)

    @property
    def max_base_radius_m(self) -> float:
        return max(g.base_radius_m for g in self.gears)


def _wrap(angle: float, period: float) -> float:
    """``angle`` reduced to [−period/2, period/2)."""
    return (angle + period / 2) % period - period / 2


def stage_geometry(system: GearSystem) -> StageGeometry:
    """Sizes, hands, centres and tooth phases of every gear of ``system`` (see the module notes)."""
    helix = system.helix_angle_deg
    alpha_t = transverse_pressure_angle(system.pressure_angle_deg, helix)
    cos_beta = math.cos(math.radians(helix))
    driven = {m.driven for m in system.meshes}
    driver = {m.driver for m in system.meshes}

    sizes: dict[str, dict[str, float | int]] = {}
    for gear in system.gears:
        r_b = gear.base_radius_m
        r_p = r_b / math.cos(alpha_t)
        teeth = gear.teeth
        if teeth is None:
            teeth = min(MAX_TEETH, max(MIN_TEETH, round(2 * r_p * cos_beta / DEFAULT_NORMAL_MODULE_M)))
        m_n = 2 * r_p / teeth * cos_beta
        tip = r_p + m_n
        root = r_p - 1.25 * m_n
        sizes[gear.name] = {"teeth": teeth, "r_b": r_b, "r_p": r_p, "tip": tip, "root": max(root, 0.3 * r_p)}

    # Centres and tooth phases: walk each train from its first gear.
    centre: dict[str, np.ndarray] = {}
    phase: dict[str, float] = {}
    neighbours: dict[str, list[tuple[str, np.ndarray]]] = {g.name: [] for g in system.gears}
    for mesh in system.meshes:
        psi = math.radians(mesh.psi_deg)
        towards_driver = -np.array([math.cos(psi), math.sin(psi)])
        neighbours[mesh.driven].append((mesh.driver, towards_driver))
        neighbours[mesh.driver].append((mesh.driven, -towards_driver))
    offset_x = 0.0
    for gear in system.gears:
        if gear.name in centre:
            continue
        # A new train: lay it out about the origin, then shift it clear of the previous trains.
        train_centre = {gear.name: np.zeros(2)}
        phase[gear.name] = 0.0
        stack = [gear.name]
        while stack:
            here = stack.pop()
            for there, direction in neighbours[here]:
                if there in train_centre:
                    continue
                a, b = sizes[here], sizes[there]
                distance = float(a["r_p"]) + float(b["r_p"])
                train_centre[there] = train_centre[here] + distance * direction
                # Interlock at the pitch point in the mid-face: a tooth of one faces a gap of the other.
                theta_here = math.atan2(direction[1], direction[0])
                pitch_here = 2 * math.pi / int(a["teeth"])
                delta = _wrap(phase[here] - theta_here, pitch_here)
                circular_pitch = 2 * math.pi * float(a["r_p"]) / int(a["teeth"])
                epsilon = -(float(a["r_p"]) * delta + circular_pitch / 2) / float(b["r_p"])
                phase[there] = theta_here + math.pi + epsilon
                stack.append(there)
        xs = [float(train_centre[n][0]) for n in train_centre]
        low = min(x - float(sizes[n]["tip"]) for n, x in zip(train_centre, xs, strict=True))
        high = max(x + float(sizes[n]["tip"]) for n, x in zip(train_centre, xs, strict=True))
        shift = 0.0 if not centre else offset_x - low + 0.05 * (high - low)
        for name, c in train_centre.items():
            centre[name] = c + np.array([shift, 0.0])
        offset_x = high + shift

    gears = []
    for gear in system.gears:
        s = sizes[gear.name]
        name = gear.name
        if name in driven and name in driver:
            role = "idler"
        elif name in driven:
            role = "output"
        elif name in driver:
            role = "input"
        else:
            role = "free"
        gears.append(
            GearGeometry(
                name=name,
                teeth=int(s["teeth"]),
                base_radius_m=float(s["r_b"]),
                pitch_radius_m=float(s["r_p"]),
                tip_radius_m=float(s["tip"]),
                root_radius_m=float(s["root"]),
                face_width_m=gear.face_width_m or DEFAULT_FACE_WIDTH_M,
                helix_angle_deg=helix,
                transverse_pressure_angle_rad=alpha_t,
                hand=-1 if name in driven else 1,
                centre_m=(float(centre[name][0]), float(centre[name][1]), 0.0),
                phase_rad=_wrap(phase[name], 2 * math.pi / int(s["teeth"])),
                role=role,
            )
        )
    return StageGeometry(tuple(gears))


def tooth_outline(gear: GearGeometry, flank_points: int = 4, land_points: int = 1) -> np.ndarray:
    """The transverse outline (mid-face, before the phase turn) as (angle, radius) pairs, shape (n, 2).

    Counter-clockwise and star-shaped about the centre (the angle increases along it), tooth 0 centred
    on angle 0.
    """
    z = gear.teeth
    pitch_angle = 2 * math.pi / z
    r_b, r_p = gear.base_radius_m, gear.pitch_radius_m
    alpha_t = gear.transverse_pressure_angle_rad
    # Half the tooth's angular thickness at the pitch circle, with backlash.
    half_pitch = (0.5 - BACKLASH / 2) * pitch_angle / 2

    def half_angle(r: np.ndarray) -> np.ndarray:
        alpha_r = np.arccos(np.clip(r_b / np.maximum(r, r_b), -1.0, 1.0))
        return half_pitch + _involute(alpha_t) - _involute(alpha_r)

    # Tip: no higher than where the flanks leave a land of 10 % of the pitch angle.
    r_tip = gear.tip_radius_m
    for _ in range(60):
        if half_angle(np.array([r_tip]))[0] >= 0.05 * pitch_angle:
            break
        r_tip = r_p + 0.95 * (r_tip - r_p)
    r_root = min(gear.root_radius_m, 0.999 * r_tip)
    radii = np.linspace(max(r_root, r_b), r_tip, flank_points)
    if r_root < r_b:
        radii = np.concatenate([[r_root], radii])
    flank = half_angle(radii)
    # The root land runs from the gap centre (−pitch/2) to the foot of the rising flank.
    foot = -flank[0]
    gap_angles: Any = np.linspace(-pitch_angle / 2, foot, land_points + 1, endpoint=False)[1:] if land_points else []
    rising = np.stack([-flank, radii], axis=1)
    tip_land = np.linspace(-flank[-1], flank[-1], land_points + 2)[1:-1]
    falling = np.stack([flank[::-1], radii[::-1]], axis=1)
    return_gap: Any = np.linspace(flank[0], pitch_angle / 2, land_points + 1, endpoint=False)[1:] if land_points else []
    one = np.concatenate(
        [
            [[-pitch_angle / 2, r_root]],
            np.stack([gap_angles, np.full(len(gap_angles), r_root)], axis=1).reshape(-1, 2),
            rising,
            np.stack([tip_land, np.full(len(tip_land), r_tip)], axis=1).reshape(-1, 2),
            falling,
            np.stack([return_gap, np.full(len(return_gap), r_root)], axis=1).reshape(-1, 2),
        ]
    )
    teeth = [one + np.array([k * pitch_angle, 0.0]) for k in range(z)]
    return np.concatenate(teeth)


def _ring_faces(n: int, a0: int, b0: int, flip: bool = False) -> np.ndarray:
    """Quads between ring a (a0..a0+n) and ring b (b0..b0+n), both closed loops, as triangles."""
    i = np.arange(n)
    j = (i + 1) % n
    t1 = np.stack([a0 + i, a0 + j, b0 + j], axis=1)
    t2 = np.stack([a0 + i, b0 + j, b0 + i], axis=1)
    faces = np.concatenate([t1, t2])
    return faces[:, ::-1] if flip else faces


def gear_mesh(gear: GearGeometry, slices: int = 5) -> tuple[np.ndarray, np.ndarray]:
    """Vertices (m, about the gear's centre) and triangles of one helical gear with a bore.

    The tooth flanks are swept along the helix (``slices`` transverse sections); faces are
    closed and wound counter-clockwise seen from outside.
    """
    # Detail per tooth, less for gears with many teeth (keeps big stages light to send and draw).
    flank, land = (4, 1) if gear.teeth <= 100 else ((3, 0) if gear.teeth <= 250 else (2, 0))
    outline = tooth_outline(gear, flank_points=flank, land_points=land)
    n = len(outline)
    b = gear.face_width_m
    zs = np.linspace(-b / 2, b / 2, slices)
    angles = outline[:, 0][None, :] + gear.phase_rad + gear.twist_rad * (zs[:, None] / b)
    radii = np.broadcast_to(outline[:, 1], angles.shape)
    side = np.stack([radii * np.cos(angles), radii * np.sin(angles), np.broadcast_to(zs[:, None], angles.shape)], -1)
    side = side.reshape(-1, 3)
    faces = [_ring_faces(n, k * n, (k + 1) * n) for k in range(slices - 1)]
    vertices = [side]
    count = len(side)
    hub = gear.hub_radius_m
    for end, z in ((0, -b / 2), (slices - 1, b / 2)):
        # End faces: the outline joined to a hub ring at the same angles (own vertices: crisp edges).
        a = angles[end]
        rim = np.stack([outline[:, 1] * np.cos(a), outline[:, 1] * np.sin(a), np.full(n, z)], axis=1)
        inner = np.stack([hub * np.cos(a), hub * np.sin(a), np.full(n, z)], axis=1)
        vertices += [rim, inner]
        faces.append(_ring_faces(n, count, count + n, flip=z < 0))
        count += 2 * n
    # The bore.
    bore_vertices, bore_faces = annulus_mesh(hub, hub, b, segments=48, inner_only=True)
    vertices.append(bore_vertices)
    faces.append(bore_faces + count)
    return np.concatenate(vertices).astype(np.float32), np.concatenate(faces).astype(np.uint32)


def annulus_mesh(
    outer_m: float, inner_m: float, length_m: float, segments: int = 48, inner_only: bool = False
) -> tuple[np.ndarray, np.ndarray]:
    """A tube along z (centred on z = 0): outer wall, end rings and, if ``inner_m > 0``, the inner wall.

    ``inner_only`` gives just an inward-facing wall of radius ``inner_m`` (a bore).  With
    ``inner_m == 0`` it is a solid cylinder.
    """
    t = np.linspace(0, 2 * math.pi, segments, endpoint=False)
    c, s = np.cos(t), np.sin(t)
    h = length_m / 2

    def ring(r: float, z: float) -> np.ndarray:
        return np.stack([r * c, r * s, np.full(segments, z)], axis=1)

    if inner_only:
        vertices = np.concatenate([ring(inner_m, -h), ring(inner_m, h)])
        return vertices, _ring_faces(segments, 0, segments, flip=True)
    parts = [ring(outer_m, -h), ring(outer_m, h)]
    faces = [_ring_faces(segments, 0, segments)]
    if inner_m > 0:
        parts += [ring(inner_m, -h), ring(inner_m, h)]
        faces.append(_ring_faces(segments, 2 * segments, 3 * segments, flip=True))
        # End rings (separate vertices for crisp edges).
        parts += [ring(outer_m, -h), ring(inner_m, -h), ring(outer_m, h), ring(inner_m, h)]
        faces.append(_ring_faces(segments, 4 * segments, 5 * segments, flip=True))
        faces.append(_ring_faces(segments, 6 * segments, 7 * segments))
    else:
        # Solid: fans to a centre point at each end.
        parts += [ring(outer_m, -h), ring(outer_m, h), np.array([[0, 0, -h], [0, 0, h]])]
        base = 2 * segments
        i = np.arange(segments)
        j = (i + 1) % segments
        centre_low, centre_high = 4 * segments, 4 * segments + 1
        faces.append(np.stack([np.full(segments, centre_low), base + j, base + i], axis=1))
        faces.append(np.stack([np.full(segments, centre_high), base + segments + i, base + segments + j], axis=1))
    return np.concatenate(parts).astype(np.float32), np.concatenate(faces).astype(np.uint32)
