"""MKL PARDISO (fabkit.pardiso): a hand-checked indefinite system, the inertia, the
upper-triangle gather, and the compliant solver giving the same fold on either backend."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from fabkit import pardiso
from fabkit.compliant import Stiffness, fold
from fabkit.compliant.model import Load, bar_hinge, energy_parts, unwrapped_angles
from fabkit.compliant.solve import Factor, seed
from fabkit.patterns import miura

needs_mkl = pytest.mark.skipif(
    not pardiso.available(), reason="MKL PARDISO does not load (pip install 'fabkit[pardiso]'); SuperLU is used"
)


def csc(dense) -> sp.csc_matrix:
    out = sp.csc_matrix(np.asarray(dense, dtype=float))
    out.sort_indices()
    return out


def test_upper_gather_by_hand() -> None:
    a = csc([[4, 1, 0], [1, 5, 2], [0, 2, 6]])
    indptr, indices, gather = pardiso.upper_gather(a)
    assert indptr.tolist() == [0, 2, 4, 5]
    assert indices.tolist() == [0, 1, 1, 2, 2]
    assert a.data[gather].tolist() == [4, 1, 5, 2, 6]


def test_upper_gather_refuses_a_missing_diagonal() -> None:
    a = sp.csc_matrix((np.array([1.0, 1.0]), np.array([1, 0]), np.array([0, 1, 2])), shape=(2, 2))
    with pytest.raises(ValueError, match="diagonal"):
        pardiso.upper_gather(a)


@needs_mkl
def test_indefinite_system_and_inertia_by_hand() -> None:
    # eigenvalues of [[2, 1], [1, -3]] are (-1 +- sqrt(29)) / 2: one positive, one negative; 1 on the third axis
    a = csc([[2, 1, 0], [1, -3, 0], [0, 0, 1]])
    f = pardiso.SymmetricFactor(*pardiso.upper_gather(a)[:2])
    f.factor(a.data[pardiso.upper_gather(a)[2]])
    b = np.array([1.0, 2.0, 3.0])
    # by hand: 2x + y = 1, x - 3y = 2 -> x = 5/7, y = -3/7; z = 3
    assert f.solve(b) == pytest.approx([5 / 7, -3 / 7, 3.0], abs=1e-14)
    assert f.inertia == (2, 1)
    # the same pattern refactorised with new numbers (the analysis is kept)
    f.factor(np.array([1.0, 0.0, 1.0, 1.0]))
    assert f.solve(b) == pytest.approx(b, abs=1e-15)
    assert f.inertia == (3, 0) and f.factorizations == 2


@needs_mkl
def test_solve_before_factor_is_refused() -> None:
    a = csc(np.eye(2))
    f = pardiso.SymmetricFactor(*pardiso.upper_gather(a)[:2])
    with pytest.raises(pardiso.PardisoError, match="before"):
        f.solve(np.ones(2))


@needs_mkl
def test_miura_hessian_solve_matches_superlu() -> None:
    model = bar_hinge(miura(6, 6, a=20.0, b=20.0, angle=60.0), Stiffness(), 0)
    x = seed(model, 0.4 * model.hinge_target, 1.0)
    ref = unwrapped_angles(model, x, np.zeros(len(model.hinges)))
    _, g, hess = energy_parts(model, x, Load(0.4 * model.hinge_target, 1e5), ref)
    fast = Factor("pardiso")
    d = fast.solve(fast.factor(hess, 0.0), g)
    exact = spla.spsolve(hess.tocsc(), g)
    assert np.abs(d - exact).max() <= 1e-8 * np.abs(exact).max()
    assert np.abs(hess @ d - g).max() <= 1e-10 * np.abs(g).max()
    # a shifted factorisation overwrites the first: its handle goes stale
    first = fast.lu = fast.factor(hess, 0.0)
    fast.factor(hess, 1.0)
    assert not fast.usable(first)


@needs_mkl
def test_compliant_fold_agrees_on_both_backends(monkeypatch) -> None:
    cp = miura(4, 4, a=20.0, b=20.0, angle=60.0)
    states = {}
    for name in ("pardiso", "superlu"):
        monkeypatch.setenv("FABKIT_COMPLIANT_BACKEND", name)
        states[name] = np.asarray(fold(cp, 60.0, 2, steps=10).vertices_coords)
    assert np.abs(states["pardiso"] - states["superlu"]).max() <= 1e-6 * 80.0
