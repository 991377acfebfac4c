"""Sums of squares: sparse polynomials, the linear maps from Gram matrices to coefficients that
an SOS program constrains, and the exact check of a certificate afterwards.

A polynomial in n variables is a :class:`Poly`, a mapping from exponent tuples to
coefficients (floats for the program, :class:`fractions.Fraction` for the exact check). An SOS
polynomial is ``b(x)' Q b(x)`` with ``b`` a list of monomials and ``Q`` positive
semidefinite; :func:`gram_map` and :func:`product_map` give the sparse matrices that take
``vec(Q)`` (row-major) to the coefficient vector of ``g(x) b(x)' Q b(x)`` over an index of
monomials, so that a whole program is a few sparse matrix products.

An SDP solver can report success on a certificate that is false. :func:`project_gram` moves a
numerical Gram matrix onto the exact affine set of matrices that represent a given polynomial
with rational coefficients (Peyrl and Parrilo's orthogonal projection), and
:func:`positive_definite_exact` decides whether the result is positive definite in integer
arithmetic (fraction-free elimination: every leading principal minor > 0).
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Iterable, Sequence
from fractions import Fraction

import numpy as np
import scipy.sparse as sp

from twr.params import finite_real, whole_number

__all__ = [
    "Poly",
    "monomials",
    "MonomialIndex",
    "gram_map",
    "product_map",
    "free_map",
    "rational",
    "project_gram",
    "positive_definite_exact",
    "min_eigenvalue_with_margin",
]


class Poly:
    """A sparse polynomial: ``terms`` maps exponent tuples (length ``n``) to coefficients."""

    __slots__ = ("n", "terms")

    def __init__(self, n: int, terms: dict | None = None) -> None:
        self.n = n
        self.terms = {k: v for k, v in (terms or {}).items() if v != 0}

    @classmethod
    def constant(cls, n: int, value) -> Poly:
        return cls(n, {(0,) * n: value})

    @classmethod
    def variable(cls, n: int, i: int, one=1) -> Poly:
        """The i-th variable (coefficient ``one``: 1 or Fraction(1))."""
        return cls(n, {tuple(int(j == i) for j in range(n)): one})

    def _lift(self, other) -> Poly:
        return other if isinstance(other, Poly) else Poly.constant(self.n, other)

    def __add__(self, other) -> Poly:
        other = self._lift(other)
        out = dict(self.terms)
        for k, v in other.terms.items():
            out[k] = out.get(k, 0) + v
        return Poly(self.n, out)

    __radd__ = __add__

    def __neg__(self) -> Poly:
        return Poly(self.n, {k: -v for k, v in self.terms.items()})

    def __sub__(self, other) -> Poly:
        return self + (-self._lift(other))

    def __rsub__(self, other) -> Poly:
        return self._lift(other) - self

    def __mul__(self, other) -> Poly:
        other = self._lift(other)
        out: dict = {}
        for (ka, va), (kb, vb) in itertools.product(self.terms.items(), other.terms.items()):
            k = tuple(a + b for a, b in zip(ka, kb, strict=True))
            out[k] = out.get(k, 0) + va * vb
        return Poly(self.n, out)

    __rmul__ = __mul__

    def __pow__(self, k: int) -> Poly:
        out = Poly.constant(self.n, 1)
        for _ in range(k):
            out = out * self
        return out

    def degree(self) -> int:
        return max((sum(k) for k in self.terms), default=0)

    def map(self, f) -> Poly:
        """The polynomial with ``f`` applied to every coefficient."""
        return Poly(self.n, {k: f(v) for k, v in self.terms.items()})

    def __call__(self, x: np.ndarray) -> np.ndarray:
        """Value at points ``x`` of shape (..., n), in floats."""
        x = np.asarray(x, dtype=float)
        out = np.zeros(x.shape[:-1])
        for k, v in self.terms.items():
            out = out + float(v) * np.prod(x ** np.asarray(k), axis=-1)
        return out


#: Largest SOS programs built: variables and total degree (C(16 + 16, 16) = 6e8 monomials
#: already; the certificates use 5 variables and degree 4).
MAX_VARIABLES, MAX_DEGREE = 16, 16


def monomials(n: int, low: int, high: int) -> list[tuple[int, ...]]:
    """Exponent tuples of n variables with total degree in [low, high], by degree."""
    n = whole_number(n, "n", low=1, high=MAX_VARIABLES)
    high = whole_number(high, "high", high=MAX_DEGREE)
    low = whole_number(low, "low", high=high)
    out = []
    for d in range(low, high + 1):
        for combo in itertools.combinations_with_replacement(range(n), d):
            out.append(tuple(combo.count(i) for i in range(n)))
    return out


class MonomialIndex:
    """Rows of the coefficient vector: each monomial gets the next row when first seen."""

    def __init__(self) -> None:
        self.row: dict[tuple[int, ...], int] = {}

    def __call__(self, k: tuple[int, ...]) -> int:
        return self.row.setdefault(k, len(self.row))

    def __len__(self) -> int:
        return len(self.row)


def _triplets(rows, cols, vals, n_cols: int):
    """(rows, columns, values, column count) of a sparse map, rows from a MonomialIndex."""
    return (np.asarray(rows), np.asarray(cols), np.asarray(vals, dtype=float), n_cols)


def product_map(g: Poly, basis: Sequence[tuple[int, ...]], index: MonomialIndex):
    """Triplets of the map vec(Q) -> coefficients of g(x) b(x)' Q b(x) (Q is k x k, vec
    row-major); turn them into a matrix with :func:`to_matrix` once the index is complete."""
    k = len(basis)
    rows, cols, vals = [], [], []
    for (i, bi), (j, bj) in itertools.product(enumerate(basis), enumerate(basis)):
        for mg, cg in g.terms.items():
            mono = tuple(a + b + c for a, b, c in zip(bi, bj, mg, strict=True))
            rows.append(index(mono))
            cols.append(i * k + j)
            vals.append(float(cg))
    return _triplets(rows, cols, vals, k * k)


def gram_map(basis: Sequence[tuple[int, ...]], index: MonomialIndex):
    """Triplets of vec(Q) -> coefficients of b(x)' Q b(x)."""
    n = len(basis[0])
    return product_map(Poly.constant(n, 1.0), basis, index)


def free_map(g: Poly, monos: Sequence[tuple[int, ...]], index: MonomialIndex):
    """Triplets of c -> coefficients of g(x) sum_k c_k x^monos[k] (a free multiplier)."""
    rows, cols, vals = [], [], []
    for col, m in enumerate(monos):
        for mg, cg in g.terms.items():
            rows.append(index(tuple(a + b for a, b in zip(m, mg, strict=True))))
            cols.append(col)
            vals.append(float(cg))
    return _triplets(rows, cols, vals, len(monos))


def to_matrix(triplets, index: MonomialIndex) -> sp.csr_matrix:
    """The sparse matrix of triplets from :func:`product_map` or :func:`free_map`, with one
    row per monomial of the (now complete) index."""
    rows, cols, vals, n_cols = triplets
    return sp.csr_matrix((vals, (rows, cols)), shape=(len(index), n_cols))


def coefficient_vector(p: Poly, index: MonomialIndex) -> np.ndarray:
    """The float coefficients of p over the rows of the index (every monomial must be there)."""
    out = np.zeros(len(index))
    for k, v in p.terms.items():
        out[index.row[k]] += float(v)
    return out


def rational(x: float, bits: int = 40) -> Fraction:
    """x rounded to a multiple of 2^-bits, as an exact fraction."""
    bits = whole_number(bits, "bits", low=1, high=1074)  # 2^-1074: the smallest double
    # exact arithmetic: 2^bits x overflows no double
    return Fraction(round(Fraction(finite_real(x, "x")) * 2**bits), 2**bits)


def product_poly(basis: Sequence[tuple[int, ...]], Q) -> Poly:
    """b(x)' Q b(x) with the coefficients of Q (exact when Q holds fractions)."""
    n = len(basis[0])
    out: dict = {}
    for (i, bi), (j, bj) in itertools.product(enumerate(basis), enumerate(basis)):
        if Q[i][j] != 0:
            k = tuple(a + b for a, b in zip(bi, bj, strict=True))
            out[k] = out.get(k, 0) + Q[i][j]
    return Poly(n, out)


def project_gram(
    Q: np.ndarray,
    basis: Sequence[tuple[int, ...]],
    target: Poly,
    blocks: Sequence[Sequence[int]] | None = None,
):
    """The exact Gram matrix (lists of fractions) nearest to ``Q`` (Frobenius norm) among those
    with b' G b = ``target`` and zeros outside ``blocks`` (lists of basis positions; one block
    of all by default), or None when ``target`` has a monomial that no product b_i b_j of one
    block gives.

    Each class of entries {(i, j) in a block: b_i + b_j = alpha} gets its residual
    target_alpha - sum Q_ij shared equally (the orthogonal projection onto the affine set)."""
    k = len(basis)
    blocks = [list(range(k))] if blocks is None else [list(b) for b in blocks]
    G = [[Fraction(0)] * k for _ in range(k)]
    classes: dict[tuple[int, ...], list[tuple[int, int]]] = {}
    for block in blocks:
        for i, j in itertools.product(block, block):
            G[i][j] = rational(0.5 * (Q[i, j] + Q[j, i]))  # symmetric exactly
            mono = tuple(a + b for a, b in zip(basis[i], basis[j], strict=True))
            classes.setdefault(mono, []).append((i, j))
    if any(v != 0 and m not in classes for m, v in target.terms.items()):
        return None
    for mono, entries in classes.items():
        residual = Fraction(target.terms.get(mono, 0)) - sum(G[i][j] for i, j in entries)
        if residual:
            share = residual / len(entries)
            for i, j in entries:
                G[i][j] += share
    return G


def positive_definite_exact(G: Sequence[Sequence[Fraction]]) -> bool:
    """Whether the symmetric rational matrix G is positive definite: G is scaled to integers
    and Bareiss's fraction-free elimination gives its leading principal minors exactly."""
    k = len(G)
    if k == 0:
        return True
    den = 1
    for row in G:
        for v in row:
            den = math.lcm(den, Fraction(v).denominator)
    A = [[int(Fraction(v) * den) for v in row] for row in G]
    prev = 1
    for p in range(k):
        if A[p][p] <= 0:  # the (p+1)-th leading principal minor
            return False
        for i in range(p + 1, k):
            for j in range(p + 1, k):
                A[i][j] = (A[i][j] * A[p][p] - A[i][p] * A[p][j]) // prev
        prev = A[p][p]
    return True


def min_eigenvalue_with_margin(G: Iterable[Iterable]) -> tuple[float, float]:
    """The smallest eigenvalue of G in doubles and the bound on its error (the rounding of G
    to doubles plus the backward error of the symmetric eigensolver, 10 k u ||G||_F): G is
    positive definite for sure when the first exceeds the second."""
    try:
        if isinstance(G, str):
            raise TypeError
        A = np.array([[float(v) for v in row] for row in G])
    except (TypeError, ValueError):
        raise ValueError(
            f"G must be a square matrix of real numbers; got {type(G).__name__}"
        ) from None
    if A.ndim != 2 or A.shape[0] != A.shape[1] or not np.isfinite(A).all():
        raise ValueError(f"G must be a square matrix of finite numbers; got shape {A.shape}")
    k = A.shape[0]
    norm = float(np.linalg.norm(A))
    return float(np.linalg.eigvalsh(A)[0]), 10.0 * k * np.finfo(float).eps * norm
