"""Mode shape → gear poses: pure functions, synthetic shapes and real modes."""

from __future__ import annotations

import math

import numpy as np
import pytest

import helidyn
from helidyn_app.viewer import poses
from helidyn_app.viewer.state import compute_shown

RADII = [0.075, 0.05, 0.1]


def shape_with(coordinate: str, values: list[float]) -> np.ndarray:
    q = np.zeros((len(values), 6))
    q[:, helidyn.COORDINATES.index(coordinate)] = values
    return q.ravel()


def rotation_angle(wxyz: np.ndarray) -> np.ndarray:
    return np.linalg.norm(poses.rotvec_from_quaternion(wxyz), axis=-1)


def test_pure_u_only_turns_gears_about_their_axes() -> None:
    translation, wxyz = poses.gear_poses(shape_with("u", [1e-3, -2e-3, 0.5e-3]), RADII)
    assert np.all(translation == 0.0)
    assert np.allclose(wxyz[:, 1:3], 0.0)  # no tilt: the rotation axis is z
    assert poses.rotvec_from_quaternion(wxyz)[:, 2] == pytest.approx([1e-3 / 0.075, -2e-3 / 0.05, 0.5e-3 / 0.1])


def test_pure_z_only_slides_gears() -> None:
    translation, wxyz = poses.gear_poses(shape_with("z", [1e-3, -2e-3, 3e-3]), RADII)
    assert np.allclose(wxyz, [1.0, 0.0, 0.0, 0.0])
    assert np.all(translation[:, :2] == 0.0)
    assert translation[:, 2] == pytest.approx([1e-3, -2e-3, 3e-3])


@pytest.mark.parametrize(("coordinate", "axis"), [("wx", 0), ("wy", 1)])
def test_tilts_are_about_x_and_y(coordinate: str, axis: int) -> None:
    translation, wxyz = poses.gear_poses(shape_with(coordinate, [7.5e-3, 0.0, -1e-2]), RADII)
    assert np.all(translation == 0.0)
    rotvec = poses.rotvec_from_quaternion(wxyz)
    assert rotvec[:, axis] == pytest.approx([0.1, 0.0, -0.1])
    assert np.allclose(np.delete(rotvec, axis, axis=1), 0.0)


def test_amplitudes_scale_linearly() -> None:
    rng = np.random.default_rng(5)
    q = rng.normal(size=18) * 1e-3
    t1, r1 = poses.gear_poses(q, RADII, scale=1.0)
    t3, r3 = poses.gear_poses(q, RADII, scale=3.0)
    t_neg, r_neg = poses.gear_poses(-q, RADII, scale=1.0)
    assert t3 == pytest.approx(3 * t1)
    assert poses.rotvec_from_quaternion(r3) == pytest.approx(3 * poses.rotvec_from_quaternion(r1))
    assert t_neg == pytest.approx(-t1)
    assert poses.rotvec_from_quaternion(r_neg) == pytest.approx(-poses.rotvec_from_quaternion(r1))
    assert np.linalg.norm(r3, axis=1) == pytest.approx(1.0)  # unit quaternions


def test_quaternion_round_trip_and_small_angles() -> None:
    rotvec = np.array([[0.0, 0.0, 0.0], [1e-14, 0.0, 0.0], [0.3, -0.2, 1.1], [0.0, 0.0, math.pi * 0.9]])
    wxyz = poses.quaternion_from_rotvec(rotvec)
    assert poses.rotvec_from_quaternion(wxyz) == pytest.approx(rotvec, abs=1e-15)
    assert wxyz[3] == pytest.approx([math.cos(0.45 * math.pi), 0.0, 0.0, math.sin(0.45 * math.pi)])


def test_mode_frames_and_interpolation() -> None:
    shape = np.arange(1.0, 7.0)
    frames = poses.mode_frames(shape, 8)
    assert frames.shape == (8, 6)
    assert frames[2] == pytest.approx(shape)  # sin(π/2)
    assert poses.frame_at(frames, 0.25) == pytest.approx(shape)
    assert poses.frame_at(frames, 1.25) == pytest.approx(shape)  # periodic
    assert poses.frame_at(frames, 0.25 + 1 / 16) == pytest.approx(0.5 * (frames[2] + frames[3]))
    assert poses.display_scale(frames, 0.1, 0.075) == pytest.approx(0.1 * 0.075 / 6.0)
    assert poses.display_scale(np.zeros((4, 6)), 0.1, 0.075) == 0.0


@pytest.fixture(scope="module")
def modes() -> helidyn.ModalResult:
    return helidyn.modal_analysis(helidyn.reference_stage())


def test_real_modes_map_dof_by_dof(modes: helidyn.ModalResult) -> None:
    radii = [g.base_radius_m for g in helidyn.reference_stage().gears]
    for i in range(modes.n_modes):
        shape = modes.shapes[:, i]
        translation, wxyz = poses.gear_poses(shape, radii, scale=1e-3)
        q = shape.reshape(-1, 6) * 1e-3
        assert translation == pytest.approx(q[:, :3])
        assert poses.rotvec_from_quaternion(wxyz) == pytest.approx(q[:, 3:] / 0.075)


def test_rigid_mode_only_turns(modes: helidyn.ModalResult) -> None:
    assert modes.kind[0] == "rigid"
    radii = [0.075] * 3
    translation, wxyz = poses.gear_poses(modes.shapes[:, 0], radii, scale=1e-3)
    assert np.allclose(translation, 0.0, atol=1e-15)
    assert np.allclose(wxyz[:, 1:3], 0.0, atol=1e-15)
    turns = poses.rotvec_from_quaternion(wxyz)[:, 2]
    assert turns[0] * turns[1] < 0 and turns[1] == pytest.approx(turns[2])  # output turns against the inputs


def test_type_a_and_b_output_gear_poses(modes: helidyn.ModalResult) -> None:
    """Type A: the output gear neither slides axially nor turns; Type B: it neither moves in y nor tilts in θy."""
    radii = [0.075] * 3
    for i in range(1, modes.n_modes):
        translation, wxyz = poses.gear_poses(modes.shapes[:, i], radii, scale=1e-3)
        rotvec = poses.rotvec_from_quaternion(wxyz)
        out = helidyn.reference_stage().gear_names.index("2")
        if modes.symmetry[i] == "A":
            assert abs(translation[out, 2]) < 1e-12 and abs(rotvec[out, 2]) < 1e-10
        else:
            assert abs(translation[out, 1]) < 1e-12 and abs(rotvec[out, 1]) < 1e-10


def test_shown_mode_scales_to_the_amplitude() -> None:
    shown = compute_shown(helidyn.reference_stage(), "mode", mode_index=2)
    q = poses.frame_at(shown.frames, 0.25)
    for amplitude in (0.04, 0.08, 0.16):
        translation, wxyz = poses.gear_poses(q, shown.base_radii_m, shown.scale(amplitude))
        peak = max(np.abs(translation).max(), (np.abs(poses.rotvec_from_quaternion(wxyz)) * 0.075).max())
        assert peak == pytest.approx(amplitude * 0.075, rel=1e-9)


def test_operating_shape_is_about_the_mean_and_rocks_with_asymmetry() -> None:
    stage = helidyn.reference_stage()
    symmetric = compute_shown(stage, "operating", f_mesh_hz=2160.0)
    asymmetric = compute_shown(stage, "operating", f_mesh_hz=2160.0, asymmetry=0.3)
    for shown in (symmetric, asymmetric):
        assert np.abs(shown.frames.mean(axis=0)).max() < 1e-12 * shown.peak_m
        assert shown.frames.shape == (poses.FRAMES_PER_CYCLE, 18)
    y2 = stage.dof_index("y2")
    # The symmetric load leaves the output gear's y still; the asymmetric one rocks it.
    assert np.abs(symmetric.frames[:, y2]).max() < 1e-12 * symmetric.peak_m
    assert np.abs(asymmetric.frames[:, y2]).max() > 0.5 * asymmetric.peak_m
    history = helidyn.forced_response(stage.with_asymmetry(0.3), [2160.0]).time_history(2160.0, periods=1)
    assert asymmetric.peak_m == pytest.approx(
        np.abs(history.displacement_m - history.displacement_m.mean(axis=0)).max(), rel=0.05
    )


def test_trace_points_follow_the_poses() -> None:
    frames = poses.mode_frames(shape_with("u", [1e-3]), 8)
    centres = np.array([[0.1, 0.0, 0.0]])
    local = np.array([[[0.075, 0.0, 0.0]]])
    paths = poses.trace_points(frames, [0.075], centres, local, scale=1.0)
    assert paths.shape == (8, 1, 1, 3)
    # A point on the base circle turned by θ = u/r moves along that circle.
    assert np.hypot(paths[..., 0] - 0.1, paths[..., 1]) == pytest.approx(np.full((8, 1, 1), 0.075))
    assert paths[2, 0, 0, 1] == pytest.approx(0.075 * math.sin(1e-3 / 0.075))
