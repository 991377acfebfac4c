"""The SOS algebra of twr.analysis.sos: polynomial products, Gram maps and the exact checks."""

from fractions import Fraction

import numpy as np

from twr.analysis import sos


def _x(n):
    return [sos.Poly.variable(n, i, Fraction(1)) for i in range(n)]


def test_poly_product_agrees_with_numbers():
    x, y = _x(2)
    p = (x + 2 * y) ** 3 - x * y + 5
    pts = np.random.default_rng(0).normal(size=(50, 2))
    direct = (pts[:, 0] + 2 * pts[:, 1]) ** 3 - pts[:, 0] * pts[:, 1] + 5
    np.testing.assert_allclose(p(pts), direct, rtol=1e-12)


def test_gram_map_gives_the_coefficients_of_b_Q_b():
    basis = sos.monomials(2, 1, 2)
    Q = np.random.default_rng(1).normal(size=(len(basis), len(basis)))
    Q = Q + Q.T
    idx = sos.MonomialIndex()
    A = sos.to_matrix(sos.gram_map(basis, idx), idx)
    coeffs = A @ Q.reshape(-1)
    exact = sos.product_poly(basis, Q)
    assert set(exact.terms) <= set(idx.row)
    for mono, row in idx.row.items():
        assert abs(coeffs[row] - exact.terms.get(mono, 0.0)) < 1e-12


def test_project_gram_represents_the_target_exactly():
    x, y = _x(2)
    target = (x * x - x * y) ** 2 + (y * y + Fraction(1, 3) * x * y) ** 2 + x**4
    basis = sos.monomials(2, 2, 2)
    rough = np.eye(3) + 1e-3  # not a representation of target
    G = sos.project_gram(rough, basis, target)
    back = sos.product_poly(basis, G)
    assert (back - target).terms == {}
    assert sos.positive_definite_exact(G)


def test_project_gram_refuses_a_monomial_the_basis_cannot_give():
    x, y = _x(2)
    assert sos.project_gram(np.eye(2), [(1, 0), (0, 1)], x * x + y) is None


def test_positive_definite_exact_decides_the_boundary():
    F = Fraction
    assert sos.positive_definite_exact([[F(2), F(1)], [F(1), F(2)]])
    # Singular (a square of x + y): positive semidefinite, not definite.
    assert not sos.positive_definite_exact([[F(1), F(1)], [F(1), F(1)]])
    # Indefinite by 1e-30 in exact arithmetic, which no double could see.
    tiny = F(1, 10**30)
    assert not sos.positive_definite_exact([[F(1), F(1)], [F(1), F(1) - tiny]])
    assert sos.positive_definite_exact([[F(1), F(1)], [F(1), F(1) + tiny]])
