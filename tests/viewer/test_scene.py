"""The viser scene without a browser: GUI controls drive the model, the model drives GUI and colours."""

from __future__ import annotations

from collections.abc import Iterator
from typing import Any

import numpy as np
import pytest
import viser

import helidyn
from helidyn_app.viewer import poses
from helidyn_app.viewer.scene import CLASS_COLOURS, ViewerScene, camera_pose, gear_colours
from helidyn_app.viewer.state import ViewerModel


@pytest.fixture
def scene() -> Iterator[ViewerScene]:
    server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    viewer = ViewerScene(server, ViewerModel.default())
    try:
        yield viewer
    finally:
        viewer.close()
        server.stop()


def choose(handle: Any, value: Any) -> None:
    """What a browser's input does: the handle's value changes and its callbacks run."""
    handle.value = value


def test_gui_mode_chooser_drives_the_model(scene: ViewerScene) -> None:
    assert scene._mode.options[2].startswith("2: 891.5 Hz B")
    choose(scene._mode, scene._mode.options[2])
    assert scene.model.shown.mode_index == 2 and scene.model.shown.symmetry == "B"
    assert tuple(scene._bodies[0].color) == CLASS_COLOURS["B"]  # the output gear, in Type B blue


def test_gui_operating_view_and_asymmetry(scene: ViewerScene) -> None:
    choose(scene._f_mesh, 1500.0)
    choose(scene._view, "operating shape")
    assert scene.model.shown.view == "operating" and scene.model.shown.f_mesh_hz == 1500.0
    choose(scene._asymmetry, 0.25)
    assert scene.model.shown.asymmetry == 0.25
    assert scene.model.shown.system.gear("3").torque_nm == pytest.approx(0.75 * 1130.0)
    assert scene._mode.disabled and not scene._f_mesh.disabled


def test_gui_display_settings(scene: ViewerScene) -> None:
    choose(scene._amplitude, 0.2)
    choose(scene._speed, 2.0)
    choose(scene._playing, False)
    choose(scene._colour, "modal energy")
    settings = scene.model.settings
    assert (settings.amplitude, settings.speed, settings.playing, settings.colour_by) == (0.2, 2.0, False, "energy")
    choose(scene._trail_box, True)
    assert scene._trails is not None and scene.model.settings.trails


def test_api_changes_show_in_the_gui(scene: ViewerScene) -> None:
    three = helidyn.three_pinion_stage()
    scene.model.show(three, "mode", mode_index=5, amplitude=0.15)
    assert len(scene._frames) == 4 and len(scene._mode.options) == 24
    assert scene._mode.value == scene._mode.options[5] and scene._amplitude.value == 0.15
    assert scene._asymmetry.disabled  # three inputs: no asymmetry
    assert scene.model.shown.mode_index == 5  # syncing the GUI did not feed back into the model


def test_pose_now_is_the_pure_mapping(scene: ViewerScene) -> None:
    shown = scene.model.shown
    scene._phase = 0.25
    translation, wxyz = scene.pose_now()
    expected = poses.gear_poses(shown.frames[12], shown.base_radii_m, shown.scale(scene.model.settings.amplitude))
    assert translation == pytest.approx(expected[0]) and wxyz == pytest.approx(expected[1])


def test_colours() -> None:
    model = ViewerModel.default()
    model.show(helidyn.reference_stage(), "mode", mode_index=10, colour_by="energy")
    energy = gear_colours(model.shown, "energy")
    out = model.shown.system.gear_names.index("2")
    assert energy[out] == (220, 40, 30)  # the output gear holds most of mode 10's energy: red
    classes = gear_colours(model.shown, "class")
    assert classes[out] == CLASS_COLOURS["A"] and all(c != classes[out] for i, c in enumerate(classes) if i != out)


def test_camera_keeps_narrow_pages_clear_of_the_panel() -> None:
    look, position = camera_pose(0.25)
    assert np.allclose(look, 0.0) and np.linalg.norm(position) == pytest.approx(2.85 * 0.25)
    look_narrow, position_narrow = camera_pose(0.25, 400, 300)
    assert look_narrow[2] < 0 and np.linalg.norm(position_narrow - look_narrow) > np.linalg.norm(position)
