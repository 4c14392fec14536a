"""Closed-form regressors against independent numpy/scipy references."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg
import torch

from torchrr.nn.regressors import (
    FIR,
    PCR,
    PLSSVD,
    REGRESSORS,
    SBTR,
    Ridge,
    fir_penalty,
)

F64 = torch.float64


def data(n=60, p=12, r=5, seed=0, dtype=F64):
    g = torch.Generator().manual_seed(seed)
    x = torch.randn(n, p, generator=g, dtype=F64)
    y = x @ torch.randn(p, r, generator=g, dtype=F64) + 0.3 * torch.randn(
        n, r, generator=g, dtype=F64
    )
    return x.to(dtype), y.to(dtype)


def close(a, b, rtol=1e-9):
    a, b = torch.as_tensor(a, dtype=F64), torch.as_tensor(b, dtype=F64)
    scale = b.abs().max().clamp_min(1e-300)
    assert float((a - b).abs().max() / scale) <= rtol, float((a - b).abs().max() / scale)


def make(name, value):
    return REGRESSORS[name](value)


LATENT = ["pcr", "plssvd", "sbtr"]
ALL = [("pcr", 3), ("ridge", 0.7), ("plssvd", 3), ("sbtr", 3), ("fir", 0.7)]


def test_registry_and_attributes():
    assert set(REGRESSORS) == {
        "pcr",
        "ridge",
        "plssvd",
        "sbtr",
        "fir",
        "fir_ridge",
        "fir_triangular",
        "fir_difference_triangular",
    }
    for name in LATENT:
        assert REGRESSORS[name].regularisation == "n_components"
        assert REGRESSORS[name].target == "window"
    assert Ridge.regularisation == "alpha" and Ridge.target == "window"
    assert FIR.regularisation == "alpha" and FIR.target == "centre"


def test_pcr_full_rank_equals_lstsq():
    x, y = data()
    est = PCR(x.shape[1]).fit(x, y)
    close(est.coef_, torch.linalg.lstsq(x, y).solution)


def test_pcr_truncated_against_numpy_svd():
    x, y = data()
    u, s, vt = np.linalg.svd(x.numpy(), full_matrices=False)
    L = 4
    ref = vt[:L].T @ np.diag(1 / s[:L]) @ u[:, :L].T @ y.numpy()  # eq. 3.19
    close(PCR(L).fit(x, y).coef_, ref)


@pytest.mark.parametrize("alpha", [0.0, 0.1, 3.0, 50.0])
def test_ridge_equals_normal_equations(alpha):
    x, y = data()
    xn, yn = x.numpy(), y.numpy()
    ref = np.linalg.solve(xn.T @ xn + alpha**2 * np.eye(xn.shape[1]), xn.T @ yn)
    close(Ridge(alpha).fit(x, y).coef_, ref, rtol=1e-10)


def test_ridge_zero_is_pseudo_inverse_on_rank_deficient():
    x, y = data(p=8)
    x = torch.cat([x, x[:, :3] + x[:, 3:6]], dim=1)  # rank 8 of 11 columns
    close(Ridge(0.0).fit(x, y).coef_, np.linalg.pinv(x.numpy()) @ y.numpy())


def test_sbtr_equals_pcr_when_y_rank_not_truncated():
    # Section 3.4: with all Y scores retained (L = rank Y) SBTR reverts to PCR(L).
    x, y = data(r=5)
    close(SBTR(5).fit(x, y).coef_, PCR(5).fit(x, y).coef_)
    # Rank-deficient Y (rank 2 in 5 columns): equal at L = 2, and SBTR(3) is out of range.
    y2 = y[:, :2] @ torch.randn(2, 5, generator=torch.Generator().manual_seed(1), dtype=F64)
    close(SBTR(2).fit(x, y2).coef_, PCR(2).fit(x, y2).coef_)
    with pytest.raises(ValueError, match="exceeds .* 2"):
        SBTR(3).fit(x, y2)


def test_sbtr_truncated_against_eq_3_35():
    x, y = data(r=6)
    ux, sx, vxt = np.linalg.svd(x.numpy(), full_matrices=False)
    uy, sy, vyt = np.linalg.svd(y.numpy(), full_matrices=False)
    L = 3
    ref = vxt[:L].T @ np.diag(1 / sx[:L]) @ ux[:, :L].T @ uy[:, :L] @ np.diag(sy[:L]) @ vyt[:L]
    close(SBTR(L).fit(x, y).coef_, ref)
    assert not torch.allclose(SBTR(L).fit(x, y).coef_, PCR(L).fit(x, y).coef_)


@pytest.mark.parametrize("L", [1, 3, 5])
def test_plssvd_equals_eq_3_44(L):
    x, y = data(r=5)
    xn, yn = x.numpy(), y.numpy()
    uxy = np.linalg.svd(xn.T @ yn, full_matrices=False)[0][:, :L]  # eq. 3.36
    t = xn @ uxy  # eq. 3.37
    ref = uxy @ np.linalg.solve(t.T @ t, t.T @ yn)  # eq. 3.44
    close(PLSSVD(L).fit(x, y).coef_, ref)
    # eq. 3.43 (with the V_xy V_xy' factor) agrees when L = rank(X'Y).
    if L == 5:
        v = np.linalg.svd(xn.T @ yn, full_matrices=False)[2].T
        close(PLSSVD(L).fit(x, y).coef_, ref @ v @ v.T)


def hankel_fir(z, u, s):
    """Eqs. 7.9-7.10 built explicitly: rows of lagged responses, centre drive targets."""
    o, m = z.shape
    n = m - s + 1
    x = np.stack([np.concatenate([z[c, w : w + s] for c in range(o)]) for w in range(n)])
    y = np.stack([u[:, w + s // 2] for w in range(n)])
    return x, y


@pytest.mark.parametrize("penalty", ["ridge", "triangular", "difference-triangular"])
def test_fir_against_normal_equations_on_fir_design(penalty):
    rng = np.random.default_rng(0)
    o, q, s, m = 2, 1, 9, 120
    u = rng.standard_normal((q, m))
    z = np.stack([np.convolve(u[0], rng.standard_normal(5), "same") for _ in range(o)])
    z += 0.05 * rng.standard_normal(z.shape)
    x, y = hankel_fir(z, u, s)
    alpha = 0.8
    # Independent penalty: eq. 7.15 (I), 7.12 (W), 7.13-7.14 (A'WA), block-diagonal.
    w = np.diag(np.abs(np.arange(s) - s // 2) + 1.0)
    a = np.eye(s) - np.eye(s, k=-1)
    m_block = {"ridge": np.eye(s), "triangular": w, "difference-triangular": a.T @ w @ a}[penalty]
    m_full = scipy.linalg.block_diag(*[m_block] * o)
    ref = np.linalg.solve(x.T @ x + alpha**2 * m_full, x.T @ y)
    # The pipeline hands FIR its windows with the lag axis apart, (n, o, s).
    est = FIR(alpha, penalty).fit(torch.from_numpy(x).reshape(-1, o, s), torch.from_numpy(y))
    close(est.coef_, ref, rtol=1e-9)
    close(fir_penalty(penalty, s, o), m_full, rtol=1e-15)
    if penalty == "ridge":  # FIR-ridge is ridge on the FIR design matrix.
        close(est.coef_, Ridge(alpha).fit(torch.from_numpy(x), torch.from_numpy(y)).coef_)
    # Window prediction of the centre drive, shape (n, q).
    assert est(torch.from_numpy(x)).shape == y.shape


def test_fir_penalty_choice_is_checked():
    with pytest.raises(ValueError, match="valid names are: ridge, triangular"):
        FIR(1.0, "lasso")


@pytest.mark.parametrize("name,value", ALL)
def test_forward_before_fit_raises(name, value):
    with pytest.raises(RuntimeError, match=r"call \.fit"):
        make(name, value)(torch.zeros(3, 12, dtype=F64))


@pytest.mark.parametrize("cls", [PCR, PLSSVD, SBTR])
def test_n_components_above_rank_raises_with_bound(cls):
    x, y = data(n=30, p=12, r=5)
    x = torch.cat([x[:, :6], x[:, :6] @ torch.ones(6, 6, dtype=F64)], dim=1)  # rank 6
    bound = {PCR: 6, PLSSVD: 5, SBTR: 5}[cls]
    cls(bound).fit(x, y)
    with pytest.raises(ValueError, match=rf"n_components={bound + 1} exceeds .*{bound}"):
        cls(bound + 1).fit(x, y)
    with pytest.raises(ValueError, match=">= 1"):
        cls(0)


def test_bad_inputs():
    x, y = data()
    with pytest.raises(ValueError, match="same number of rows"):
        PCR(2).fit(x, y[:-1])
    with pytest.raises(ValueError, match="2-D"):
        PCR(2).fit(x[None], y)
    with pytest.raises(TypeError, match="dtype"):
        PCR(2).fit(x, y.float())
    with pytest.raises(ValueError, match="NaN or Inf"):
        PCR(2).fit(x.clone().fill_(float("nan")), y)
    est = PCR(2).fit(x, y)
    with pytest.raises(TypeError, match="dtype"):
        est(x.float())
    with pytest.raises(ValueError, match="12 columns"):
        est(x[:, :5])
    with pytest.raises(ValueError, match=">= 0"):
        Ridge(-1.0)


@pytest.mark.parametrize("name,value", ALL)
def test_state_dict_round_trip_into_fresh_instance(name, value, tmp_path):
    x, y = data(r=1 if name == "fir" else 5)
    est = make(name, value).fit(x, y)
    assert "coef_" in est.state_dict()
    torch.save(est.state_dict(), tmp_path / "m.pt")
    fresh = make(name, value)
    assert "coef_" not in fresh.state_dict()
    fresh.load_state_dict(torch.load(tmp_path / "m.pt", weights_only=True))
    torch.testing.assert_close(fresh(x), est(x), rtol=0, atol=0)


@pytest.mark.parametrize("name,value", ALL)
def test_batch_consistency_and_shapes(name, value):
    x, y = data(r=1 if name == "fir" else 5)
    est = make(name, value).fit(x, y)
    xb = torch.randn(3, 7, 12, dtype=F64)
    out = est(xb)
    assert out.shape == (3, 7, y.shape[1])
    torch.testing.assert_close(out, torch.stack([est(xi) for xi in xb]))


@pytest.mark.parametrize("name,value", ALL)
def test_gradcheck_forward(name, value):
    x, y = data(n=20, p=12, r=1 if name == "fir" else 3)
    est = make(name, value).fit(x, y)
    xi = torch.randn(4, 12, dtype=F64, requires_grad=True)
    assert torch.autograd.gradcheck(est, (xi,))


@pytest.mark.parametrize("name,value", ALL)
def test_float32_matches_float64(name, value):
    # Documented tolerance: float32 predictions within 1e-4 (relative to max) of float64 on
    # well-conditioned data (condition number ~10 here).
    x, y = data(r=1 if name == "fir" else 5)
    e64 = make(name, value).fit(x, y)
    e32 = make(name, value).fit(x.float(), y.float())
    assert e32.coef_.dtype == torch.float32
    close(e32(x.float()), e64(x), rtol=1e-4)


def test_svd_sign_flip_is_deterministic():
    from torchrr.nn.regressors.base import svd_flipped

    x, _ = data()
    u, s, v, rank = svd_flipped(x)
    idx = u.abs().argmax(dim=0)
    assert bool((u.gather(0, idx[None]) > 0).all())
    close(u * s @ v.mT, x, rtol=1e-12)
    u2, _, v2, _ = svd_flipped(-x)
    close(u2, u, rtol=1e-10)  # the sign convention is carried by U
    close(v2, -v, rtol=1e-10)
    assert rank == 12
