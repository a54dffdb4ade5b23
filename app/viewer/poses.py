"""From DOF displacements to gear poses: pure functions, no viser.

A gear's six DOF are ``x, y, z, wx, wy, u`` (:data:`helidyn.COORDINATES`): translations of its
centre, and rotations expressed as base-circle displacements, so ``θx = wx/r``, ``θy = wy/r``,
``θz = u/r`` with r the gear's base radius.  A pose is the translation ``s·(x, y, z)`` and the
rotation by the vector ``s·(θx, θy, θz)`` (exactly, by the exponential map: a pure ``u`` turns
the gear about its own axis only), with one display scale ``s`` for the whole stage.

An *animation* is a loop of displacement frames, shape (n_frames, n_dof): a mode shape swung
sinusoidally, or an operating deflection shape (the steady state about its mean over one mesh
period).  The display scale makes the largest displacement of the loop (translation or
base-circle displacement, any gear, any frame) equal to ``amplitude`` × the largest base radius.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

__all__ = [
    "FRAMES_PER_CYCLE",
    "display_scale",
    "frame_at",
    "gear_poses",
    "mode_frames",
    "operating_frames",
    "quaternion_from_rotvec",
    "rotvec_from_quaternion",
    "trace_points",
]

#: Frames stored per animation cycle (the loop interpolates between them).
FRAMES_PER_CYCLE = 48


def quaternion_from_rotvec(rotvec: np.ndarray) -> np.ndarray:
    """Unit quaternions (w, x, y, z) of rotation vectors, shape (..., 3) → (..., 4)."""
    rotvec = np.asarray(rotvec, dtype=float)
    angle = np.linalg.norm(rotvec, axis=-1, keepdims=True)
    half = 0.5 * angle
    # sin(θ/2)/θ, with its limit 1/2 at θ = 0.
    factor = np.where(angle > 1e-12, np.sin(half) / np.where(angle > 1e-12, angle, 1.0), 0.5 - angle**2 / 48)
    return np.concatenate([np.cos(half), factor * rotvec], axis=-1)


def rotvec_from_quaternion(wxyz: np.ndarray) -> np.ndarray:
    """Inverse of :func:`quaternion_from_rotvec` (rotation angles below π)."""
    wxyz = np.asarray(wxyz, dtype=float)
    w = wxyz[..., :1]
    xyz = wxyz[..., 1:]
    s = np.linalg.norm(xyz, axis=-1, keepdims=True)
    angle = 2 * np.arctan2(s, w)
    factor = np.where(s > 1e-12, angle / np.where(s > 1e-12, s, 1.0), 2.0)
    return factor * xyz


def gear_poses(
    displacement: np.ndarray, base_radii_m: Sequence[float], scale: float = 1.0
) -> tuple[np.ndarray, np.ndarray]:
    """Translations (n_gears, 3) and rotations (n_gears, 4, as w x y z) of every gear.

    Parameters
    ----------
    displacement : array, shape (6·n_gears,)
        DOF values in the order of ``system.dof_names`` (x, y, z, wx, wy, u per gear), m.
    base_radii_m : sequence of float
        Base radius of each gear, in the same order.
    scale : float
        Display magnification applied to every DOF.
    """
    q = np.asarray(displacement, dtype=float).reshape(-1, 6) * scale
    radii = np.asarray(base_radii_m, dtype=float)
    if radii.shape != (q.shape[0],):
        raise ValueError(f"{q.shape[0]} gears in the displacement, {radii.size} base radii")
    translation = q[:, :3].copy()
    rotvec = q[:, 3:] / radii[:, None]
    return translation, quaternion_from_rotvec(rotvec)


def mode_frames(shape: np.ndarray, n_frames: int = FRAMES_PER_CYCLE) -> np.ndarray:
    """One cycle of a mode swinging: ``φ·sin(2π k / n)``, shape (n_frames, n_dof)."""
    phase = 2 * math.pi * np.arange(n_frames) / n_frames
    return np.sin(phase)[:, None] * np.asarray(shape, dtype=float)[None, :]


def operating_frames(displacement_m: np.ndarray) -> np.ndarray:
    """The displacement over one period about its mean (frames = the samples of one period)."""
    x = np.asarray(displacement_m, dtype=float)
    return x - x.mean(axis=0, keepdims=True)


def display_scale(frames: np.ndarray, amplitude: float, reference_length_m: float) -> float:
    """Magnification that shows the loop's largest displacement as ``amplitude × reference_length_m``.

    0 for a loop that does not move.
    """
    peak = float(np.max(np.abs(frames), initial=0.0))
    if peak <= 0.0 or not math.isfinite(peak):
        return 0.0
    return amplitude * reference_length_m / peak


def frame_at(frames: np.ndarray, cycle_phase: float) -> np.ndarray:
    """Displacement at a point of the loop (``cycle_phase`` in cycles, any real), linearly interpolated."""
    n = frames.shape[0]
    position = (cycle_phase % 1.0) * n
    k = int(position) % n
    fraction = position - math.floor(position)
    result: np.ndarray = (1.0 - fraction) * frames[k] + fraction * frames[(k + 1) % n]
    return result


def trace_points(
    frames: np.ndarray,
    base_radii_m: Sequence[float],
    centres_m: np.ndarray,
    local_points_m: np.ndarray,
    scale: float,
) -> np.ndarray:
    """Paths of points fixed to the gears over the loop, shape (n_frames, n_gears, n_points, 3).

    ``local_points_m`` (n_gears, n_points, 3) are given about each gear's centre ``centres_m``
    (n_gears, 3), in the undeformed stage.
    """
    n_frames = frames.shape[0]
    out = np.empty((n_frames, *local_points_m.shape))
    for k in range(n_frames):
        translation, wxyz = gear_poses(frames[k], base_radii_m, scale)
        rotation = _matrices(wxyz)
        out[k] = centres_m[:, None, :] + translation[:, None, :] + np.einsum("gij,gpj->gpi", rotation, local_points_m)
    return out


def _matrices(wxyz: np.ndarray) -> np.ndarray:
    w, x, y, z = (wxyz[:, i] for i in range(4))
    return np.stack(
        [
            np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], axis=-1),
            np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], axis=-1),
            np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], axis=-1),
        ],
        axis=1,
    )
