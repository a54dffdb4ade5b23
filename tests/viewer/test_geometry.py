"""Drawn gears: tooth count, radii, helix twist and hand, closed meshes, centre distances."""

from __future__ import annotations

import math

import numpy as np
import pytest

import helidyn
from helidyn_app.viewer.geometry import (
    DEFAULT_FACE_WIDTH_M,
    GearGeometry,
    annulus_mesh,
    gear_mesh,
    stage_geometry,
    tooth_outline,
    transverse_pressure_angle,
)


def signed_volume(vertices: np.ndarray, faces: np.ndarray) -> float:
    v = vertices.astype(float)
    a, b, c = v[faces[:, 0]], v[faces[:, 1]], v[faces[:, 2]]
    return float(np.einsum("ij,ij->i", a, np.cross(b, c)).sum() / 6)


def tooth_tips(vertices: np.ndarray, gear: GearGeometry, z: float) -> np.ndarray:
    """Polar angles of the tooth tips (centre of each cluster of tip vertices) in the plane ``z``."""
    radius = np.hypot(vertices[:, 0], vertices[:, 1])
    on_tip = (np.abs(vertices[:, 2] - z) < 1e-6) & (radius > gear.pitch_radius_m + 0.5 * gear.normal_module_m)
    angles = np.sort(np.arctan2(vertices[on_tip, 1], vertices[on_tip, 0]) % (2 * math.pi))
    pitch = 2 * math.pi / gear.teeth
    # Split into clusters at gaps wider than half a pitch (the tooth gaps).
    gaps = np.flatnonzero(np.diff(angles) > 0.5 * pitch)
    clusters = np.split(angles, gaps + 1)
    if len(clusters) > 1 and angles[0] + 2 * math.pi - angles[-1] < 0.5 * pitch:  # a cluster across 0
        clusters[0] = np.concatenate([clusters[-1] - 2 * math.pi, clusters[0]])
        clusters.pop()
    return np.array([c.mean() for c in clusters])


@pytest.fixture(scope="module")
def reference_geometry():  # type: ignore[no-untyped-def]
    return stage_geometry(helidyn.reference_stage())


def test_reference_sizes(reference_geometry) -> None:  # type: ignore[no-untyped-def]
    stage = helidyn.reference_stage()
    alpha_t = transverse_pressure_angle(20.0, 30.0)
    assert math.degrees(alpha_t) == pytest.approx(22.796, abs=1e-3)
    for gear in reference_geometry.gears:
        assert gear.teeth == 47
        assert gear.base_radius_m == 0.075
        assert gear.pitch_radius_m == pytest.approx(0.075 / math.cos(alpha_t))
        assert gear.normal_module_m == pytest.approx(0.003, rel=2e-3)  # the preset's 3 mm module
        assert gear.tip_radius_m == pytest.approx(gear.pitch_radius_m + gear.normal_module_m)
        assert gear.root_radius_m == pytest.approx(gear.pitch_radius_m - 1.25 * gear.normal_module_m)
        assert gear.face_width_m == stage.gear(gear.name).face_width_m == 0.04


def test_mesh_has_the_teeth_and_radii(reference_geometry) -> None:  # type: ignore[no-untyped-def]
    gear = reference_geometry.gear("2")
    vertices, faces = gear_mesh(gear)
    radius = np.hypot(vertices[:, 0], vertices[:, 1])
    assert radius.max() == pytest.approx(gear.tip_radius_m, rel=1e-5)
    outer = radius[radius > gear.hub_radius_m * 1.01]
    assert outer.min() == pytest.approx(gear.root_radius_m, rel=1e-5)
    assert np.abs(vertices[:, 2]).max() == pytest.approx(gear.face_width_m / 2, rel=1e-6)
    for z in (-gear.face_width_m / 2, 0.0, gear.face_width_m / 2):
        assert len(tooth_tips(vertices, gear, z)) == 47
    # Closed and wound outwards: the enclosed volume is that of the toothed ring.
    annulus = math.pi * (gear.pitch_radius_m**2 - gear.hub_radius_m**2) * gear.face_width_m
    assert signed_volume(vertices, faces) == pytest.approx(annulus, rel=0.02)
    assert faces.max() < len(vertices)


def test_helix_twist_and_hands(reference_geometry) -> None:  # type: ignore[no-untyped-def]
    for gear in reference_geometry.gears:
        vertices, _ = gear_mesh(gear)
        b = gear.face_width_m
        back = tooth_tips(vertices, gear, -b / 2)
        front = tooth_tips(vertices, gear, b / 2)
        pitch = 2 * math.pi / gear.teeth
        # Turn from back to front face = b·tan β / r_p, counter-clockwise for right hand.
        expected = gear.hand * b * math.tan(math.radians(30.0)) / gear.pitch_radius_m
        assert math.degrees(abs(expected)) == pytest.approx(16.26, abs=0.01)
        turn = front[:, None] - back[None, :] - expected
        wrapped = (turn + pitch / 2) % pitch - pitch / 2
        assert np.abs(wrapped).min(axis=1).max() < 1e-3 * pitch
        assert gear.twist_rad == pytest.approx(expected)
    # The output gear is driven (left hand); the pinions drive it (right hand): opposite hands.
    assert reference_geometry.gear("2").hand == -1
    assert reference_geometry.gear("1").hand == reference_geometry.gear("3").hand == 1


def test_defaults_without_teeth_or_face_width() -> None:
    stage = helidyn.reference_stage().with_gears(teeth=None, face_width_m=None)
    for gear in stage_geometry(stage).gears:
        assert gear.teeth == 47  # 3 mm normal module on the 75 mm base circle
        assert gear.face_width_m == DEFAULT_FACE_WIDTH_M
    small = stage_geometry(helidyn.reference_stage().with_gears(teeth=None, base_radius_m=0.01))
    assert all(g.teeth == 12 for g in small.gears)  # never fewer than 12
    custom = stage_geometry(helidyn.reference_stage().with_gears(teeth=20))
    vertices, _ = gear_mesh(custom.gears[0])
    assert len(tooth_tips(vertices, custom.gears[0], 0.0)) == 20


def _centre(geometry, name: str) -> np.ndarray:  # type: ignore[no-untyped-def]
    return np.array(geometry.gear(name).centre_m[:2])


@pytest.mark.parametrize("preset", ["reference", "three_pinion", "four_pinion"])
def test_centre_distances_and_directions(preset: str) -> None:
    stage = helidyn.preset(preset)
    geometry = stage_geometry(stage)
    for mesh in stage.meshes:
        driver, driven = geometry.gear(mesh.driver), geometry.gear(mesh.driven)
        line = _centre(geometry, mesh.driver) - _centre(geometry, mesh.driven)
        assert np.linalg.norm(line) == pytest.approx(driver.pitch_radius_m + driven.pitch_radius_m)
        psi = math.radians(mesh.psi_deg)
        # The driver sits at −(cos ψ, sin ψ) from the driven gear: perpendicular to the line of action.
        assert line / np.linalg.norm(line) == pytest.approx([-math.cos(psi), -math.sin(psi)], abs=1e-12)
        line_of_action = np.array([-math.sin(psi), math.cos(psi)])
        assert float(line @ line_of_action) == pytest.approx(0.0, abs=1e-12)
    assert geometry.gear("2").centre_m == (0.0, 0.0, 0.0)


def test_reference_and_three_pinion_layout() -> None:
    ref = stage_geometry(helidyn.reference_stage())
    a = 2 * ref.gear("2").pitch_radius_m
    assert _centre(ref, "1") == pytest.approx([-a, 0.0], abs=1e-12)
    assert _centre(ref, "3") == pytest.approx([a, 0.0], abs=1e-12)
    three = stage_geometry(helidyn.three_pinion_stage())
    for name, psi in (("1", 0.0), ("3", 120.0), ("4", 240.0)):
        expected = -a * np.array([math.cos(math.radians(psi)), math.sin(math.radians(psi))])
        assert _centre(three, name) == pytest.approx(expected, abs=1e-12)
    # Pinions never overlap one another.
    centres = [_centre(three, n) for n in ("1", "3", "4")]
    for i in range(3):
        for j in range(i):
            assert np.linalg.norm(centres[i] - centres[j]) > 2 * three.gear("1").tip_radius_m


@pytest.mark.parametrize("preset", ["reference", "three_pinion"])
def test_teeth_interlock_at_the_pitch_point(preset: str) -> None:
    """Where two gears touch, a tooth of one faces a gap of the other (in the mid-face)."""
    stage = helidyn.preset(preset)
    geometry = stage_geometry(stage)
    for mesh in stage.meshes:
        for here, there in ((mesh.driven, mesh.driver), (mesh.driver, mesh.driven)):
            gear = geometry.gear(here)
            towards = _centre(geometry, there) - _centre(geometry, here)
            contact = math.atan2(towards[1], towards[0])
            pitch = 2 * math.pi / gear.teeth
            offset = ((contact - gear.phase_rad) / pitch) % 1.0  # 0: a tooth, 0.5: a gap
            if here == mesh.driven:
                driven_offset = offset
            else:
                driver_offset = offset
        assert (driven_offset + driver_offset) % 1.0 == pytest.approx(0.5, abs=1e-9)


def test_outline_is_star_shaped() -> None:
    gear = stage_geometry(helidyn.reference_stage()).gear("1")
    outline = tooth_outline(gear)
    assert np.all(np.diff(outline[:, 0]) >= -1e-12)
    assert outline[-1, 0] - outline[0, 0] < 2 * math.pi


def test_tubes_are_closed() -> None:
    vertices, faces = annulus_mesh(0.03, 0.01, 0.02)
    assert signed_volume(vertices, faces) == pytest.approx(math.pi * (0.03**2 - 0.01**2) * 0.02, rel=0.01)
    vertices, faces = annulus_mesh(0.03, 0.0, 0.02)
    assert signed_volume(vertices, faces) == pytest.approx(math.pi * 0.03**2 * 0.02, rel=0.01)


def test_many_teeth_stay_light() -> None:
    stage = helidyn.reference_stage().with_gears(teeth=1000, base_radius_m=1.5)
    gear = stage_geometry(stage).gears[0]
    vertices, faces = gear_mesh(gear)
    assert len(tooth_tips(vertices, gear, 0.0)) == 1000
    assert len(vertices) < 60_000 and faces.max() < len(vertices)
