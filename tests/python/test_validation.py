# The CPU reference's validation hooks against NumPy: the energy per term, J and r, and H = J^T J,
# g = J^T r, for an editor state with every kind of term (docs/design.md#energy), at its own
# parameters and at jittered ones.
import numpy as np
import pytest

import facesculpt
from conftest import NOSE_DRAG, mouth_drag2d, jittered, rotation


@pytest.fixture
def edited(model):
    e = facesculpt.Editor(model, backend="cpu")
    e.apply(NOSE_DRAG)
    e.apply(mouth_drag2d(model))  # projection targets: E_M
    return e


def dense(jac):
    rows, cols = jac["rows"], jac["cols"]
    assert len(np.unique(rows * jac["shape"][1] + cols)) == len(rows)  # no entry twice
    J = np.zeros(jac["shape"])
    J[rows, cols] = jac["values"]
    return J


def relative(a, b):
    return np.max(np.abs(a - b)) / np.max(np.abs(b))


@pytest.mark.parametrize("jitter", [False, True])
def test_energy_terms_are_the_residuals_squared(model, edited, jitter):
    p = jittered(edited.params(), model.variance, 11) if jitter else None
    e = edited.energy_terms(p)
    assert set(e) == set(facesculpt.TERMS) | {"E"}
    assert all(e[t] > 0 for t in facesculpt.TERMS), e  # drags, a 2D drag, overlaps, anatomy, alphas
    jac = edited.jacobian(p)
    r, term = jac["r"], jac["term"]
    assert r.shape == (jac["shape"][0],) and term.shape == r.shape
    for i, name in enumerate(facesculpt.TERMS):
        assert e[name] == pytest.approx(np.sum(r[term == i] ** 2), rel=1e-12)
    assert e["E"] == pytest.approx(sum(e[t] for t in facesculpt.TERMS), rel=1e-14)
    assert e["E"] == pytest.approx(r @ r, rel=1e-12)


def test_the_energy_is_the_one_the_solve_reported(model):
    e = facesculpt.Editor(model, backend="cpu")
    e.apply(NOSE_DRAG)
    rep = e.apply(mouth_drag2d(model))
    assert e.energy_terms()["E"] == pytest.approx(rep["energy_after"], rel=1e-9)


@pytest.mark.parametrize("jitter", [False, True])
def test_normal_equations_are_jt_j_and_jt_r(model, edited, jitter):
    p = jittered(edited.params(), model.variance, 12) if jitter else None
    jac = edited.jacobian(p)
    K, N = model.patch_count, model.block_size
    assert jac["shape"][1] == K * N
    J, r = dense(jac), jac["r"]
    assert np.array_equal(J, edited.jacobian(p, dense=True)["J"])
    ne = edited.normal_equations(p)
    H, g = ne["H"], ne["g"]
    assert H.shape == (K * N, K * N) and g.shape == (K * N,)
    assert relative(H, J.T @ J) < 1e-9
    assert relative(g, J.T @ r) < 1e-9
    assert np.array_equal(H, H.T)
    # The blocks are H's non-zero pattern: every diagonal block and one per neighbouring pair.
    blocks, rows, cols = ne["blocks"], ne["block_rows"], ne["block_cols"]
    assert blocks.shape == (len(rows), N, N)
    assert all((k, k) in set(zip(rows.tolist(), cols.tolist())) for k in range(K))
    for b in range(len(rows)):
        assert np.array_equal(blocks[b], H[rows[b] * N:(rows[b] + 1) * N, cols[b] * N:(cols[b] + 1) * N])
    covered = np.zeros((K, K), bool)
    covered[rows, cols] = True
    assert np.all(H.reshape(K, N, K, N).transpose(0, 2, 1, 3)[~covered] == 0)


def test_the_gradient_is_half_the_energy_slope(model, edited):
    # E(x (+) eps d) - E(x (-) eps d) = 2 eps (2 g . d) + O(eps^3), with the update of
    # AlmProblem::apply_update: R <- exp([d theta]x) R, t <- t + d t, alpha <- alpha + d alpha.
    p = jittered(edited.params(), model.variance, 13)
    g = edited.normal_equations(p)["g"]
    N = model.block_size
    d = np.random.default_rng(14).normal(size=g.shape)

    def moved(eps):
        D = (eps * d).reshape(-1, N)
        return {"R": np.stack([rotation(D[k, :3]) @ p["R"][k] for k in range(len(D))]),
                "t": p["t"] + D[:, 3:6], "alpha": p["alpha"] + D[:, 6:]}

    eps = 1e-5
    slope = (edited.energy_terms(moved(eps))["E"] - edited.energy_terms(moved(-eps))["E"]) / (2 * eps)
    assert slope == pytest.approx(2 * g @ d, rel=1e-5)


def test_params_are_checked(model, edited):
    p = edited.params()
    with pytest.raises(ValueError, match=r"\"t\" must have shape \(60, 3\)"):
        edited.energy_terms(dict(p, t=p["t"][:5]))
    with pytest.raises(ValueError, match="\"alpha\" has NaN"):
        edited.energy_terms(dict(p, alpha=p["alpha"] * np.nan))
    with pytest.raises(ValueError, match="needs \"R\""):
        edited.jacobian({"t": p["t"], "alpha": p["alpha"]})
