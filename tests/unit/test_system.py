"""The data model: construction, validation messages, JSON, variants."""

from __future__ import annotations

import copy
import json
import math
from typing import Any

import pytest

import helidyn
from helidyn import GearSystem, ModelError


def reference_dict() -> dict[str, Any]:
    return helidyn.reference_stage().to_dict()


def test_reference_stage_is_table1(reference: GearSystem) -> None:
    assert reference.name == "reference"
    assert reference.helix_angle_deg == 30.0
    assert [g.name for g in reference.gears] == ["2", "1", "3"]
    for gear in reference.gears:
        assert (gear.mass_kg, gear.polar_inertia_kg_m2, gear.diametral_inertia_kg_m2, gear.base_radius_m) == (
            4.14,
            0.0116,
            0.0058,
            0.075,
        )
    for mesh in reference.meshes:
        assert mesh.driven == "2"
        assert (mesh.mean_stiffness_n_per_m, mesh.stiffness_amplitude_n_per_m, mesh.te_amplitude_m) == (2e8, 5e6, 1e-6)
    assert [m.psi_deg for m in reference.meshes] == [0.0, 180.0]
    assert reference.gear("1").torque_nm == reference.gear("3").torque_nm == 1130.0


def test_dof_names_follow_the_document(reference: GearSystem) -> None:
    assert reference.dof_names == tuple(c + g for g in ("2", "1", "3") for c in ("x", "y", "z", "wx", "wy", "u"))


def test_json_round_trip(reference: GearSystem) -> None:
    text = reference.to_json()
    again = GearSystem.from_json(text)
    assert again == reference
    assert json.loads(text)["gears"][0]["support_stiffness_n_per_m"]["wx"] == 4.4e8


def test_save_and_load(tmp_path: Any, reference: GearSystem) -> None:
    path = tmp_path / "stage.json"
    reference.save(path)
    assert GearSystem.load(path) == reference


def test_output_torque_balances_the_inputs() -> None:
    stage = helidyn.reference_stage().with_asymmetry(0.25)
    torques = stage.torques_nm()
    r = 0.075
    assert torques["2"] / r == pytest.approx(torques["1"] / r + torques["3"] / r, rel=1e-15)
    assert torques["3"] == pytest.approx(0.75 * 1130.0, rel=1e-15)


def test_asymmetry_definition() -> None:
    e = 0.1
    stage = helidyn.reference_stage().with_asymmetry(e)
    t1, t3 = stage.gear("1").torque_nm, stage.gear("3").torque_nm
    assert abs(t1 - t3) / t1 == pytest.approx(e, rel=1e-12)


@pytest.mark.parametrize("bad", [-0.1, 1.5, math.nan, "0.1"])
def test_asymmetry_out_of_range(bad: Any) -> None:
    with pytest.raises(ModelError, match="asymmetry"):
        helidyn.reference_stage().with_asymmetry(bad)


def test_asymmetry_needs_two_inputs(three_pinion: GearSystem) -> None:
    with pytest.raises(ModelError, match="exactly two input gears"):
        three_pinion.with_asymmetry(0.1)


def _mutate(path: str, value: Any) -> dict[str, Any]:
    data = copy.deepcopy(reference_dict())
    target: Any = data
    parts = path.replace("]", "").replace("[", ".").split(".")
    for part in parts[:-1]:
        target = target[int(part)] if part.isdigit() else target[part]
    last = parts[-1]
    if value is _DELETE:
        del target[last]
    else:
        target[int(last) if last.isdigit() else last] = value
    return data


_DELETE = object()


@pytest.mark.parametrize(
    ("path", "value", "field", "fragment"),
    [
        ("gears[1].mass_kg", -4.14, "gears[1].mass_kg", "positive"),
        ("gears[0].base_radius_m", 0.0, "gears[0].base_radius_m", "positive"),
        ("gears[2].polar_inertia_kg_m2", math.nan, "gears[2].polar_inertia_kg_m2", "finite"),
        ("gears[2].diametral_inertia_kg_m2", math.inf, "gears[2].diametral_inertia_kg_m2", "finite"),
        ("gears[1].mass_kg", "heavy", "gears[1].mass_kg", "number"),
        ("gears[1].mass_kg", True, "gears[1].mass_kg", "number"),
        ("helix_angle_deg", 60.0, "helix_angle_deg", "[0, 60)"),
        ("helix_angle_deg", -1.0, "helix_angle_deg", "[0, 60)"),
        ("damping_ratio", 1.0, "damping_ratio", "[0, 1)"),
        ("gears[1].support_stiffness_n_per_m.y", -1.0, "gears[1].support_stiffness_n_per_m.y", ">= 0"),
        ("gears[1].support_stiffness_n_per_m.z", math.inf, "gears[1].support_stiffness_n_per_m.z", "finite"),
        ("meshes[0].mean_stiffness_n_per_m", 0.0, "meshes[0].mean_stiffness_n_per_m", "positive"),
        ("meshes[1].stiffness_amplitude_n_per_m", 3e8, "meshes[1].stiffness_amplitude_n_per_m", "exceed"),
        ("meshes[1].te_amplitude_m", -1e-6, "meshes[1].te_amplitude_m", ">= 0"),
        ("meshes[0].driver", "7", "meshes[0].driver", "does not exist"),
        ("meshes[1].driven", "3", "meshes[1].driven", "differ"),
        ("gears[2].name", "1", "gears[2].name", "already used"),
        ("gears[0].name", "a b", "gears[0].name", "letters"),
        ("gears[0].torque_nm", 5.0, "gears[0].torque_nm", "must be 0"),
        ("gears[1].colour", "red", "gears[1].colour", "unknown field"),
        ("gears[1].mass_kg", _DELETE, "gears[1].mass_kg", "required"),
        ("meshes[0].psi_deg", None, "meshes[0].psi_deg", "number"),
    ],
)
def test_validation_names_field_and_value(path: str, value: Any, field: str, fragment: str) -> None:
    with pytest.raises(ModelError) as info:
        GearSystem.from_dict(_mutate(path, value))
    assert info.value.field == field
    message = str(info.value)
    assert message.startswith(field), message
    assert fragment in message
    if value is not _DELETE and isinstance(value, (int, float)) and not isinstance(value, bool):
        assert repr(value) in message or str(value) in message


def test_unsupported_translation_names_gear_and_direction() -> None:
    data = reference_dict()
    data["gears"][1]["support_stiffness_n_per_m"]["x"] = 0.0  # x never enters a mesh at psi = 0
    with pytest.raises(ModelError) as info:
        GearSystem.from_dict(data)
    assert info.value.field == "gears[1].support_stiffness_n_per_m.x"
    assert "gear '1'" in str(info.value) and "'x'" in str(info.value)


def test_a_pinion_without_y_support_rolls_along_its_mesh() -> None:
    # y1 and u1 are both free; the mesh only fixes y1 + u1, so y1 = -u1 deforms nothing.
    data = reference_dict()
    data["gears"][1]["support_stiffness_n_per_m"]["y"] = 0.0
    with pytest.raises(ModelError) as info:
        GearSystem.from_dict(data)
    assert info.value.field == "gears[1].support_stiffness_n_per_m.y"


def test_a_mesh_restrains_y_once_every_gear_is_held_in_torsion() -> None:
    # With all rotations supported, y1 alone deforms mesh 1-2, so the mesh holds it.
    data = reference_dict()
    for gear in data["gears"]:
        gear["support_stiffness_n_per_m"]["u"] = 1e8
    data["gears"][1]["support_stiffness_n_per_m"]["y"] = 0.0
    stage = GearSystem.from_dict(data)
    assert helidyn.modal_analysis(stage).frequencies_hz[0] > 1.0


def test_torsional_support_removes_the_free_rotation() -> None:
    data = reference_dict()
    data["gears"][0]["support_stiffness_n_per_m"]["u"] = 1e8
    stage = GearSystem.from_dict(data)
    assert stage.assembly.rigid_modes.shape[1] == 0
    assert helidyn.modal_analysis(stage).frequencies_hz[0] > 1.0


def test_repeated_pair_and_odd_loop_are_rejected() -> None:
    data = reference_dict()
    data["meshes"].append(dict(data["meshes"][0], psi_deg=90.0))
    with pytest.raises(ModelError, match="repeats the pair"):
        GearSystem.from_dict(data)
    data = reference_dict()
    data["meshes"].append(dict(data["meshes"][0], driver="1", driven="3", psi_deg=90.0))
    with pytest.raises(ModelError, match="odd loop"):
        GearSystem.from_dict(data)


def test_two_outputs_in_one_train_are_rejected() -> None:
    data = reference_dict()
    data["gears"].append(dict(data["gears"][0], name="4"))
    data["meshes"].append(dict(data["meshes"][0], driven="4", psi_deg=90.0))
    with pytest.raises(ModelError, match="both only driven"):
        GearSystem.from_dict(data)


def test_invalid_json_text() -> None:
    with pytest.raises(ModelError, match="invalid JSON"):
        GearSystem.from_json("{not json")


def test_errors_are_value_errors() -> None:
    assert issubclass(ModelError, ValueError) and issubclass(ModelError, helidyn.HelidynError)
    assert issubclass(helidyn.ConvergenceError, RuntimeError)


def test_variants_revalidate(reference: GearSystem) -> None:
    with pytest.raises(ModelError, match="helix_angle_deg"):
        reference.replace(helix_angle_deg=75.0)
    softer = reference.with_support_scale(0.5)
    assert softer.gear("1").support_stiffness_n_per_m.y == pytest.approx(1e8)
    stiffer_mesh = reference.with_meshes(mean_stiffness_n_per_m=3e8)
    assert all(m.mean_stiffness_n_per_m == 3e8 for m in stiffer_mesh.meshes)
    assert reference.with_input_torque(500.0).torques_nm()["2"] == pytest.approx(1000.0)


def test_presets_registry() -> None:
    assert set(helidyn.PRESETS) >= {"reference", "three_pinion"}
    with pytest.raises(ModelError, match="unknown preset"):
        helidyn.preset("nope")
