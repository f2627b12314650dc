# Shared fixtures of the Python module's tests (docs/python.md). ctest runs them with
# PYTHONPATH at the built module and FACESCULPT_TEST_MODEL at the test model (tests/CMakeLists.txt);
# by hand:
#   PYTHONPATH=build/python FACESCULPT_TEST_MODEL=build/tests/test-model.fsm python3 -m pytest -q -rs tests/python
import os

import numpy as np
import pytest

import facesculpt


@pytest.fixture(scope="session")
def model_path():
    path = os.environ.get("FACESCULPT_TEST_MODEL")
    if not path or not os.path.isfile(path):
        raise RuntimeError("set FACESCULPT_TEST_MODEL to a model file (ctest's test_model fixture writes "
                           "build/tests/test-model.fsm); it is %r" % path)
    return path


@pytest.fixture(scope="session")
def model(model_path):
    return facesculpt.load_model(model_path)


@pytest.fixture
def cpu(model):
    return facesculpt.Editor(model, backend="cpu")


@pytest.fixture(scope="module")
def vulkan_editor(model):
    """One Vulkan editor per test module (lavapipe compiles the kernels once), validation layer
    on; the tests that use it are skipped, with the reason, when no device takes it."""
    if not facesculpt.has_vulkan:
        pytest.skip("this build of facesculpt has no Vulkan backend")
    try:
        editor = facesculpt.Editor(model, backend="vulkan", validation=True, fallback=False)
    except facesculpt.Error as e:
        pytest.skip("no Vulkan device: %s" % e)
    yield editor
    assert editor.validation_messages == 0, editor.last_validation_message


@pytest.fixture
def gpu(vulkan_editor):
    vulkan_editor.reset()
    return vulkan_editor


def rms(a, b):
    return float(np.sqrt(np.mean(np.sum((np.asarray(a) - np.asarray(b)) ** 2, axis=1))))


def rotation(w):
    """exp([w]x): the rotation by |w| radians about w (Rodrigues), as AlmProblem::apply_update."""
    angle = np.linalg.norm(w)
    if angle == 0:
        return np.eye(3)
    k = w / angle
    K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + np.sin(angle) * K + (1 - np.cos(angle)) * K @ K


def jittered(params, variance, seed, angle=0.03, shift=0.5):
    """Parameters near `params`, as tests/solver_fixtures.h jitters them: rotations of about
    `angle` rad, translations of about `shift` mm, alphas moved by about a standard deviation."""
    rng = np.random.default_rng(seed)
    K = params["R"].shape[0]
    R = np.stack([rotation(angle * rng.normal(size=3)) @ params["R"][k] for k in range(K)])
    t = params["t"] + shift * rng.normal(size=params["t"].shape)
    alpha = params["alpha"] + rng.normal(size=params["alpha"].shape) * np.sqrt(variance)
    return {"R": R, "t": t, "alpha": alpha}


# A nose-tip drag, 8 mm forward.
NOSE_DRAG = {"op": "drag", "landmark": "nose_tip", "by": [0, 0, 8], "inner": 15, "outer": 40}


def mouth_drag2d(model, px=(12, -6)):
    """A 2D drag of the left mouth corner by `px` pixels in a front view centred on it (its
    projection: E_M targets): the view looks at the corner from 600 mm in front."""
    corner = model.mean_face[model.landmarks["mouth_corner_l"]].tolist()
    view = {"eye": [corner[0], corner[1], corner[2] + 600], "target": corner, "up": [0, 1, 0], "fov_deg": 30,
            "width": 800, "height": 800}
    return {"op": "drag2d", "landmark": "mouth_corner_l", "view": view, "to_px": [400 + px[0], 400 + px[1]],
            "inner": 10, "outer": 30}
