# Editing through the module on the CPU reference: ops as dicts and JSON, their reports and log,
# errors, undo and redo, gestures, sessions and export.
import json

import numpy as np
import pytest

import facesculpt
from conftest import NOSE_DRAG


def test_nose_drag_moves_the_nose_tip_and_only_near_it(model, cpu):
    nose = model.landmarks["nose_tip"]
    X0 = cpu.face()
    target = X0[nose] + np.array([0, 0, 8.0])
    rep = cpu.apply(NOSE_DRAG)
    assert rep["op"] == "drag" and rep["solved"] and rep["gn_iterations"] >= 1
    assert rep["energy_after"] < rep["energy_before"]
    assert rep["h2d_bytes"] == 0 and rep["d2h_bytes"] == 0  # the CPU moves nothing to a device
    X = cpu.face()
    assert X.shape == X0.shape
    # The handle weighs 100 holds: the tip goes most of the 8 mm towards its target.
    assert np.linalg.norm(X[nose] - X0[nose]) > 6
    assert np.linalg.norm(X[nose] - target) < 2
    # Within the inner sphere (15 mm) all of it moves; well beyond the outer one (40 mm) the
    # face stays where it was (measured: 2.4 mm at least; 0.34 mm at most and 0.04 RMS).
    d = np.linalg.norm(X0 - X0[nose], axis=1)
    moved = np.linalg.norm(X - X0, axis=1)
    assert moved[d < 15].min() > 1.5
    assert moved[d > 60].max() < 0.5
    assert np.sqrt(np.mean(moved[d > 60] ** 2)) < 0.1
    assert moved[d > 80].max() < 0.25
    assert cpu.undo_depth == 1 and len(cpu.log()) == 1


def test_json_string_dict_and_log_replay_agree(model, cpu):
    cpu.apply(NOSE_DRAG)
    cpu.apply({"op": "symmetry", "on": True})
    cpu.apply({"op": "drag", "landmark": "mouth_corner_l", "by": np.array([4.0, 0, 0])})  # NumPy arrays are lists
    log = cpu.log()
    assert [op["op"] for op in log] == ["drag", "symmetry", "drag"]
    assert log[0]["landmark"] == "nose_tip" and log[0]["by"] == [0, 0, 8]
    # The same ops as JSON strings, and the log replayed, give the same face bit for bit.
    other = facesculpt.Editor(model, backend="cpu")
    for op in (NOSE_DRAG, {"op": "symmetry", "on": True}, {"op": "drag", "landmark": "mouth_corner_l", "by": [4, 0, 0]}):
        other.apply(json.dumps(op))
    assert np.array_equal(other.face(), cpu.face())
    replayed = facesculpt.Editor(model, backend="cpu")
    reports = replayed.run(log)
    assert len(reports) == 3 and all(r["op"] == op["op"] for r, op in zip(reports, log))
    assert np.array_equal(replayed.face(), cpu.face())
    assert cpu.symmetry and cpu.mode == "direct"


@pytest.mark.parametrize("op, says", [
    ({"op": "dragg", "landmark": "nose_tip"}, "op: unknown op 'dragg'"),
    ({"landmark": "nose_tip"}, "op: needs \"op\": NAME"),
    ({"op": "drag", "landmark": "nose_top", "by": [0, 0, 1]}, "nose_top"),
    ({"op": "drag", "vertex": 10 ** 7, "by": [0, 0, 1]}, "10000000"),
    ({"op": "drag", "landmark": "nose_tip", "to": [0, float("nan"), 0]}, "\"to\" has NaN"),
    ({"op": "drag", "landmark": "nose_tip", "by": [0, 0, 1], "speed": 3}, "speed"),
    ({"op": "drag", "landmark": "nose_tip", "by": [0, 0, 1e6]}, "by"),
    ({"op": "semantic", "feature": "height", "value": 1}, "height"),
    ({"op": "bone", "bone": "skull", "pc": 999, "value": 1}, "999"),
    ("{\"op\": \"drag\",", "op: not JSON"),
])
def test_a_bad_op_raises_one_line_naming_it_and_changes_nothing(model, cpu, op, says):
    X0 = cpu.face()
    with pytest.raises(ValueError) as e:
        cpu.apply(op)
    message = str(e.value)
    assert says in message, message
    assert "\n" not in message
    if isinstance(op, dict) and op.get("op") in ("drag", "semantic", "bone"):
        assert message.startswith("op (%s): " % op["op"]), message
    assert cpu.log() == [] and cpu.undo_depth == 0 and np.array_equal(cpu.face(), X0)


def test_refusals_and_arguments_raise(model, cpu):
    with pytest.raises(facesculpt.Error) as e:
        cpu.apply({"op": "bake"}, gesture="begin")  # not a gesture
    assert "bake" in str(e.value)
    with pytest.raises(ValueError, match="gesture 'drag'"):
        cpu.apply(NOSE_DRAG, gesture="drag")
    with pytest.raises(ValueError, match="unknown backend 'metal'"):
        facesculpt.Editor(model, backend="metal")
    with pytest.raises(TypeError):
        cpu.apply(42)
    with pytest.raises(facesculpt.Error, match="not vulkan"):
        cpu.device_normal_equations()
    assert cpu.log() == []


def test_a_list_of_ops_is_read_whole_before_any_runs(cpu):
    with pytest.raises(ValueError) as e:
        cpu.run([NOSE_DRAG, {"op": "bake"}, {"op": "drag", "landmark": "nose_tip", "by": [0, "up", 0]}])
    assert str(e.value).startswith("op 2 (drag): \"by\"") and "\n" not in str(e.value)
    assert cpu.log() == []  # nothing ran


def test_vulkan_falls_back_to_the_cpu_only_when_allowed(model):
    with pytest.warns(RuntimeWarning, match="using the cpu backend"):
        e = facesculpt.Editor(model, backend="vulkan", device="no such device")
    assert e.backend == "cpu" and "vulkan unavailable" in e.fallback_note
    with pytest.raises(facesculpt.Error, match="vulkan unavailable"):
        facesculpt.Editor(model, backend="vulkan", device="no such device", fallback=False)


def test_undo_returns_exactly_the_mean_face_and_redo_the_edit(model, cpu):
    X0 = cpu.face()
    assert np.max(np.abs(X0 - model.mean_face)) < 1e-9  # the rest parameters reproduce the mean face
    cpu.apply(NOSE_DRAG)
    cpu.apply({"op": "semantic", "feature": "age", "value": 10})  # bakes the drag, then a slider
    X2 = cpu.face()
    assert cpu.mode == "semantic" and cpu.undo_depth == 2
    cpu.apply({"op": "undo"})
    cpu.apply({"op": "undo"})
    assert np.array_equal(cpu.face(), X0)  # bit for bit
    assert cpu.mode == "direct" and cpu.undo_depth == 0 and cpu.redo_depth == 2
    cpu.apply({"op": "redo"})
    cpu.apply({"op": "redo"})
    assert np.array_equal(cpu.face(), X2)
    assert [op["op"] for op in cpu.log()] == ["drag", "semantic", "undo", "undo", "redo", "redo"]
    cpu.reset()
    assert np.array_equal(cpu.face(), X0) and cpu.log() == []


def test_a_gesture_is_one_step_and_ends_as_the_whole_op(model, cpu):
    whole = facesculpt.Editor(model, backend="cpu")
    whole.apply(NOSE_DRAG)
    cpu.apply(dict(NOSE_DRAG, by=[0, 0, 3]), gesture="begin")
    assert cpu.in_gesture
    with pytest.raises(facesculpt.Error, match="under way"):
        cpu.apply({"op": "bake"})
    cpu.apply(dict(NOSE_DRAG, by=[0, 0, 6]), gesture="move")
    cpu.apply(NOSE_DRAG, gesture="end")
    assert not cpu.in_gesture and cpu.undo_depth == 1 and len(cpu.log()) == 1
    assert np.array_equal(cpu.face(), whole.face())  # the end solves as the logged op replays


def test_params_describe_the_face(model, cpu):
    cpu.apply(NOSE_DRAG)
    p = cpu.params()
    K, M = model.patch_count, model.modes
    assert p["R"].shape == (K, 3, 3) and p["t"].shape == (K, 3) and p["alpha"].shape == (K, M)
    RtR = np.einsum("kji,kjl->kil", p["R"], p["R"])
    assert np.max(np.abs(RtR - np.eye(3))) < 1e-9  # rotations
    assert np.abs(p["alpha"]).max() > 0
    bones = cpu.bones()
    assert bones["skull"].shape[1] == 3 and bones["jaw"].shape[1] == 3
    c = cpu.constraints()
    assert c["positions"]["target"].shape == (len(c["positions"]["vertex"]), 3)
    assert model.landmarks["nose_tip"] in c["positions"]["vertex"]
    assert c["weights"]["E_P"] == 30 and c["weights"]["E_A"] == 500  # direct mode (docs/design.md#weights)


def test_session_round_trip_and_export(model, cpu, tmp_path):
    cpu.apply(NOSE_DRAG)
    cpu.apply({"op": "bone", "bone": "jaw", "pc": 0, "value": 1})
    cpu.apply({"op": "undo"})
    session = tmp_path / "s.json"
    cpu.save_session(str(session))
    saved = json.loads(session.read_text())
    assert saved["format"] == "facesculpt-session" and saved["model"] == model.identity
    assert [op["op"] for op in saved["ops"]] == ["drag", "bone", "undo"]
    other = facesculpt.Editor(model, backend="cpu", seed=7)
    opened = other.open_session(str(session))
    assert opened == {"ops": 3, "backend": "cpu", "exact": True}
    assert np.array_equal(other.face(), cpu.face()) and other.seed == 1 and other.redo_depth == 1

    # The whole character: the face first, where face() puts it; MakeHuman's 163 bones; weights
    # that sum to 1.
    ch = cpu.character()
    assert ch["positions"].shape[0] > cpu.face().shape[0] + 9000
    assert np.abs(ch["positions"][: cpu.face().shape[0]] - cpu.face()).max() < 1e-9
    assert len(ch["bones"]) == 163 and ch["parents"][0] == -1 and ch["heads"].shape == (163, 3)
    assert np.allclose(ch["weights"].sum(axis=1), 1, atol=1e-5) and ch["joints"].max() < 163
    assert ch["triangles"].max() < ch["positions"].shape[0]

    glb = tmp_path / "head.glb"
    cpu.export(str(glb))
    assert glb.read_bytes()[:4] == b"glTF"
    # The GLB is re-editable: its character code opens as the session did, to the same face.
    again = facesculpt.Editor(model, backend="cpu", seed=3)
    assert again.open_session(str(glb)) == {"ops": 3, "backend": "cpu", "exact": True}
    assert np.array_equal(again.face(), cpu.face()) and again.redo_depth == 1
    # The expressions on the face now: 53 ARKit shapes; jawOpen drops the chin, the face stays.
    face = cpu.face()
    shapes = cpu.expressions()
    assert len(shapes) == 53 and shapes["jawOpen"].shape == face.shape
    assert shapes["jawOpen"][model.landmarks["pogonion"], 1] < -10
    assert np.array_equal(cpu.face(), face)
    with pytest.raises(facesculpt.Error, match="head.stl"):
        cpu.export(str(tmp_path / "head.stl"))
    with pytest.raises(facesculpt.Error, match="nowhere"):
        other.open_session(str(tmp_path / "nowhere.json"))
