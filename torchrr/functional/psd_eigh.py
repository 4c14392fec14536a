"""Leading eigenpairs of a numerically rank-deficient Gram matrix, through its pivoted Cholesky.

The Gram matrix of band-limited windows has a numerical rank far below its size (about a third
of ``p`` at ``1e-5 s_max`` for the nonlinear quarter car at 1 kHz), and the regressors keep only
the eigenpairs above a cutoff. A full ``eigh`` pays ``O(p^3)`` for all of them. A Cholesky
factorisation with complete pivoting (LAPACK ``?pstrf``) stops at rank ``r``, when every
remaining pivot lies below a tolerance, and gives ``P'GP = L L' + (0 ⊕ S)`` with ``L (p, r)``
and a positive semi-definite Schur complement ``S``. The nonzero eigenpairs of ``L L'`` are
those of the ``r x r`` matrix ``L'L = W diag(w) W'``, with eigenvectors ``P L W / sqrt(w)``; by
Weyl's inequality each eigenvalue moves by at most ``||S||_2`` from G's.

:func:`gram_eigh` takes this route only where it is as accurate as the Gram route itself: it
measures ``||S||_2`` (Lanczos, ``scipy.sparse.linalg.eigsh``) and accepts the factorisation
when ``||S||_2`` is at most the resolution ``noise_floor * lambda_max`` below which the Gram
route counts a component as rounding (:func:`torchrr.nn.regressors.base.gram_rank_tol`), so
that no eigenvalue moves by more than what that route already treats as noise. Otherwise, on
CUDA (whose ``eigh`` is fast) and in float32 (whose Gram route is refused at these ranks,
:func:`torchrr.nn.regressors.base.gram_route`) it takes ``torch.linalg.eigh``. A spectrum
whose tail is spread evenly over many coordinates defeats the pivoting (its Schur complement
keeps a large norm while every diagonal entry is small) and is refused by that check.

Measured on the nonlinear quarter car at 1 kHz (one thread, ``benchmarks/scale.py``): rank
``r`` 0.67-0.73 p, ``||S||_2`` 0.24-0.37 of the resolution, and 1.5x (p = 4000) to 1.8-2.1x
(p = 6000-8000) faster than ``eigh``. With two worker processes on two cores, eigh's
memory-bound tridiagonalisation slowed both while the factorisation does not: the 1 kHz
study's fits took 315 s instead of 730 s (``benchmarks/scale.py --study``).
"""

from __future__ import annotations

import numpy as np
import scipy.linalg
import scipy.sparse.linalg
import torch
from threadpoolctl import threadpool_limits
from torch import Tensor

__all__ = ["PIVOT_TOLERANCE", "MIN_PIVOTED_SIZE", "MAX_PIVOTED_RANK", "gram_eigh"]

#: The pivoted Cholesky stops at pivots below this fraction of the resolution
#: (``noise_floor * lambda_max``). Its Schur complement then measured ``||S||_2`` at 0.24 to
#: 0.37 of the resolution for p from 1200 to 8000 (at 1/8: up to 0.87; :func:`gram_eigh`
#: checks it every time).
PIVOT_TOLERANCE: float = 1.0 / 16.0

#: Below this size ``torch.linalg.eigh`` is cheap and is taken directly.
MIN_PIVOTED_SIZE: int = 1024

#: Above this fraction of ``p`` the ``r x r`` eigendecomposition saves too little
#: (``0.8^3 = 0.5`` of the work, before the factorisation's own cost).
MAX_PIVOTED_RANK: float = 0.8


def _descending_eigh(gram: Tensor) -> tuple[Tensor, Tensor]:
    evals, vecs = torch.linalg.eigh(gram)
    return evals.flip(0), vecs.flip(1)


def _largest_eigenvalue(a: np.ndarray) -> float:
    """``lambda_max`` of the symmetric ``a`` (Lanczos; a dense ``eigvalsh`` when small)."""
    if a.shape[0] <= 64:
        return float(np.linalg.eigvalsh(a)[-1])
    # A fixed start vector keeps the result deterministic; 1e-6 is ample for a threshold.
    v0 = np.ones(a.shape[0], dtype=a.dtype)
    return float(
        scipy.sparse.linalg.eigsh(a, k=1, which="LA", v0=v0, tol=1e-6, return_eigenvectors=False)[0]
    )


def _pivoted_factor(gram: np.ndarray, noise_floor: float) -> tuple[Tensor, np.ndarray] | None:
    """``(L', piv)`` with ``G[piv][:, piv] = L L' + (0 ⊕ S)``, or ``None`` where the route
    would not pay (high rank) or not be accurate enough (``||S||_2`` above the resolution)."""
    p = gram.shape[0]
    lam_max = _largest_eigenvalue(gram)
    if not lam_max > 0.0:
        return None
    resolution = noise_floor * lam_max
    (pstrf,) = scipy.linalg.get_lapack_funcs(("pstrf",), (gram,))
    # G is symmetric, so its C-ordered buffer is also its Fortran-ordered one.
    factor, piv, rank, info = pstrf(gram.T, lower=1, tol=PIVOT_TOLERANCE * resolution)
    if info < 0 or rank > MAX_PIVOTED_RANK * p or rank == 0:
        return None
    piv = piv - 1
    # The factor is Fortran-ordered: its first columns, transposed, are a C-ordered L'.
    upper = torch.from_numpy(factor[:, :rank].T).triu_()
    rest = piv[rank:]
    lower_rest = upper[:, rank:].numpy()
    schur = gram[np.ix_(rest, rest)] - lower_rest.T @ lower_rest
    if rest.size and _largest_eigenvalue(schur) > resolution:
        return None
    return upper, piv


def gram_eigh(gram: Tensor, noise_floor: float, vector_floor: float) -> tuple[Tensor, Tensor]:
    """Descending eigenvalues of a positive semi-definite Gram matrix, and the eigenvectors of
    those above ``vector_floor * lambda_max``.

    By the pivoted Cholesky route of this module where it is accurate (see there) and faster,
    else ``torch.linalg.eigh``. Either way the eigenvalues above ``noise_floor * lambda_max``
    agree with ``eigh``'s to that resolution; below it the pivoted route returns only the
    ``r`` eigenvalues of ``L L'`` (the rest are zero to that resolution) and the caller must
    not read them as G's.

    Args:
        gram: the Gram matrix (CPU float64 for the pivoted route; any tensor for ``eigh``).
        noise_floor: relative eigenvalue level of rounding in ``gram`` (e.g. ``min(n, p) eps``
            for ``X'X``).
        vector_floor: relative eigenvalue level down to which eigenvectors are returned
            (those between half of it and it are returned too, so that a caller's cutoff on
            ``sqrt`` of the eigenvalues never misses one); at least ``noise_floor`` is
            sensible.

    Returns:
        ``evals (m,)`` in descending order (``m = p``, or the pivoted rank ``r``) and
        ``vecs (p, k)``, orthonormal columns for the ``k`` leading eigenvalues (all ``p`` on
        the ``eigh`` route).

    Shape:
        - gram: ``(p, p)``.
    """
    p = gram.shape[0]
    if p < MIN_PIVOTED_SIZE or gram.device.type != "cpu" or gram.dtype != torch.float64:
        return _descending_eigh(gram)
    dense = gram.detach().contiguous().numpy()
    # scipy's BLAS would otherwise start one thread per core inside each worker process.
    with threadpool_limits(limits=torch.get_num_threads(), user_api="blas"):
        try:
            found = _pivoted_factor(dense, noise_floor)
        except scipy.sparse.linalg.ArpackError:  # Lanczos did not converge: no check, no route
            found = None
    if found is None:
        return _descending_eigh(gram)
    upper, piv = found
    evals, small_vecs = _descending_eigh(upper @ upper.mT)
    keep = int((evals > 0.5 * vector_floor * float(evals[0])).sum()) if evals.numel() else 0
    vecs = gram.new_zeros(p, keep)
    if keep:
        vecs[torch.from_numpy(piv)] = (upper.mT @ small_vecs[:, :keep]) / evals[:keep].sqrt()
    return evals, vecs
