# The Vulkan backend against the CPU reference through the module, as a validation script would
# run it (docs/python.md#validation): the same ops give the same face, and the device's J^T J
# and gradient match the CPU's within float32 (the tolerances of tests/vulkan_solver_test.cc,
# NormalEquationsMatchTheCpuReference). Skipped, with the reason, when no device takes it.
import numpy as np
import pytest

import facesculpt
from conftest import NOSE_DRAG, mouth_drag2d, jittered, rms

def ops(model):
    """An op of every kind that moves the face, each mode in turn (direct, semantic, anatomical)."""
    return [
        NOSE_DRAG,
        mouth_drag2d(model),
        {"op": "semantic", "feature": "bmi", "value": 4},
        {"op": "bone_move", "bone": "jaw", "translate": [0, -2, 0], "rotate_deg": [4, 0, 0]},
    ]


def test_the_backend_is_the_device(gpu):
    assert gpu.backend == "vulkan" and gpu.backend_description.startswith("vulkan (")
    assert gpu.fallback_note == ""


def test_cpu_and_vulkan_give_the_same_faces(model, gpu):
    cpu = facesculpt.Editor(model, backend="cpu")
    for op in ops(model):
        rc, rg = cpu.apply(op), gpu.apply(op)
        assert rg["h2d_bytes"] > 0 and rg["d2h_bytes"] > 0, op["op"]
        assert rms(gpu.face(), cpu.face()) < 0.05, op["op"]  # mm
        # Both results in the CPU's double-precision energy.
        assert gpu.energy_terms()["E"] == pytest.approx(cpu.energy_terms()["E"], rel=1e-3), op["op"]
    assert gpu.mode == cpu.mode == "anatomical"
    moved = np.linalg.norm(cpu.face() - model.mean_face, axis=1)
    assert moved.max() > 5  # the ops did move the face


@pytest.mark.parametrize("jitter", [False, True])
def test_device_normal_equations_match_the_cpu_reference(model, gpu, jitter):
    gpu.apply(NOSE_DRAG)
    gpu.apply(mouth_drag2d(model))
    p = jittered(gpu.params(), model.variance, 7) if jitter else None
    cpu, dev = gpu.normal_equations(p), gpu.device_normal_equations(p)
    assert np.array_equal(dev["block_rows"], cpu["block_rows"])
    assert np.array_equal(dev["block_cols"], cpu["block_cols"])
    hmax = np.abs(cpu["blocks"]).max()
    assert np.abs(dev["blocks"] - cpu["blocks"]).max() < 1e-5 * hmax
    assert np.abs(dev["H"] - cpu["H"]).max() < 1e-5 * hmax
    # g sums residuals that nearly cancel (overlaps of 0.1 mm on coordinates of 100 mm), so
    # float32 keeps fewer of its digits: 2e-3 of g at jittered parameters (measured 4e-6). At a
    # solve's end g is all cancellation (its largest entry 3e-4 of its largest term |J_ij r_i|),
    # so there the bound is on the terms (measured 1.2e-5 of the largest).
    gerr = np.abs(dev["g"] - cpu["g"]).max()
    jac = gpu.jacobian(p)
    terms = np.bincount(jac["cols"], np.abs(jac["values"] * jac["r"][jac["rows"]]), minlength=len(cpu["g"]))
    assert gerr < 1e-4 * terms.max()
    if jitter:
        assert gerr < 2e-3 * np.abs(cpu["g"]).max()
    e = gpu.energy_terms(p)["E"]
    assert gpu.device_energy(p) == pytest.approx(e, rel=1e-4)
    # The editor goes on from its own parameters, whatever the device last held.
    X = gpu.face()
    gpu.apply({"op": "undo"})
    gpu.apply({"op": "redo"})
    assert np.array_equal(gpu.face(), X)


def test_device_hooks_are_refused_during_a_gesture(gpu):
    gpu.apply(NOSE_DRAG, gesture="begin")
    with pytest.raises(facesculpt.Error, match="gesture"):
        gpu.device_normal_equations()
    gpu.apply(NOSE_DRAG, gesture="end")
    assert gpu.device_normal_equations()["g"].shape == (gpu.params()["t"].shape[0] * (6 + gpu.params()["alpha"].shape[1]),)
