"""Dense linear algebra on tiny matrices (n <= 8) with little per-call overhead (internal).

The grasp closing solves thousands of 4- to 7-dimensional systems; ``numpy.linalg``'s wrappers
cost 5-10 us per call there, several times the work itself. These call LAPACK through
``scipy.linalg.lapack`` (imported on first use: importing the core stays light), the same
routines numpy calls (``gesv``, ``syevd``, ``gesdd``), so the results are LAPACK's to rounding.
"""

from __future__ import annotations

from typing import Any

import numpy as np

_LAPACK: Any = None


def _lapack() -> Any:
    global _LAPACK
    if _LAPACK is None:
        from scipy.linalg import lapack

        _LAPACK = lapack
    return _LAPACK


def solve(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """x with ``a x = b`` (``a (n, n)``, ``b (n,)``), LU with partial pivoting (LAPACK gesv).

    Raises:
        numpy.linalg.LinAlgError: ``a`` is exactly singular (a zero pivot), as
            :func:`numpy.linalg.solve`.
    """
    _, _, x, info = _lapack().dgesv(a, b)
    if info != 0:
        raise np.linalg.LinAlgError("singular matrix")
    return x


def eigh(a: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(eigenvalues ascending ``(n,)``, eigenvectors as columns ``(n, n)``) of the symmetric
    ``a`` (its upper triangle; LAPACK syevd, as :func:`numpy.linalg.eigh`)."""
    w, v, info = _lapack().dsyevd(a, compute_v=1, lower=0)
    if info != 0:
        return np.linalg.eigh(a)
    return w, v


def svd(a: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(singular values ``(k,)``, V^T ``(n, n)``) of ``a (m, n)`` (LAPACK gesdd, full V)."""
    _, s, vt, info = _lapack().dgesdd(a, compute_uv=1, full_matrices=1)
    if info != 0:
        _, s, vt = np.linalg.svd(a)
    return s, vt


def null_space(rows: np.ndarray) -> np.ndarray:
    """``(n, n - r)`` an orthonormal basis of the vectors orthogonal to the rows of ``rows
    (m, n)`` (r its numerical rank: singular values above 1e-10 of the largest)."""
    if rows.shape[0] == 0:
        return np.eye(rows.shape[1])
    s, vt = svd(rows)
    rank = int(np.count_nonzero(s > 1e-10 * s[0])) if s.size else 0
    return vt[rank:].T


__all__ = ["eigh", "null_space", "solve", "svd"]
