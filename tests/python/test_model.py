# The model as the module shows it: sizes, shapes and dtypes of what it exposes, and a file that
# is not a model.
import numpy as np
import pytest

import facesculpt


def test_load_model_shapes(model, model_path):
    V, K, M = model.vertex_count, model.patch_count, model.modes
    assert model.path == model_path
    assert V > 1000 and K == 60 and M == 5  # the fixture: 60 patches (tests/CMakeLists.txt), 5 modes
    assert model.block_size == 6 + M
    assert len(model.identity) == 16 and int(model.identity, 16) >= 0

    X = model.mean_face
    assert X.shape == (V, 3) and X.dtype == np.float64 and np.isfinite(X).all()
    extent = X.max(axis=0) - X.min(axis=0)
    assert (extent > 100).all() and (extent < 500).all()  # a head, in millimetres

    faces = model.faces
    assert len(faces) > 1000 and all(len(f) >= 3 for f in faces)
    used = np.unique(np.concatenate([np.asarray(f) for f in faces]))
    assert used.min() >= 0 and used.max() < V
    T = model.triangles
    assert T.shape == (sum(len(f) - 2 for f in faces), 3) and T.max() < V

    lm = model.landmarks
    assert {"nose_tip", "pogonion", "mouth_corner_l", "mouth_corner_r"} <= set(lm)
    assert all(0 <= v < V for v in lm.values())
    # The nose tip is the face's most forward landmark (+z out of the face).
    assert X[lm["nose_tip"], 2] == max(X[v, 2] for v in lm.values())

    assert model.semantics[:3] == ["age", "bmi", "gender"]
    lo, hi, unit = model.semantic_ranges["age"]
    assert unit == "year" and 0 < lo < hi < 120
    assert model.bone_modes["skull"] > 0 and model.bone_modes["jaw"] > 0
    mirror = model.mirror
    assert mirror.shape == (V,) and mirror.min() >= 0 and mirror.max() < V
    # The mirror of the left mouth corner is (near) the right one.
    assert np.linalg.norm(X[mirror[lm["mouth_corner_l"]]] - X[lm["mouth_corner_r"]]) < 1
    var = model.variance
    assert var.shape == (K, M) and (var >= 0).all()
    assert model.sample_count > 0
    # Each sample weighs the skin it stands for: together the skin over bone, a few hundred cm^2
    # of a head (docs/design.md#anatomy-weight).
    S = model.sample_count
    w, sv = model.sample_weights, model.sample_vertices
    assert w.shape == (S,) and sv.shape == (S,) and (w > 0).all()
    assert sv.min() >= 0 and sv.max() < V
    area_cm2 = w.sum() * model.unit_area / 100
    assert 200 < area_cm2 < 2000, area_cm2


def test_load_model_errors_name_the_file(tmp_path):
    with pytest.raises(facesculpt.Error) as e:
        facesculpt.load_model(str(tmp_path / "missing.fsm"))
    assert "missing.fsm" in str(e.value) and "\n" not in str(e.value)

    bad = tmp_path / "bad.fsm"
    bad.write_bytes(b"not a model at all")
    with pytest.raises(facesculpt.Error) as e:
        facesculpt.load_model(str(bad))
    assert "bad.fsm" in str(e.value) and "\n" not in str(e.value)
