"""Exact discretization of small linear systems in pure Python (the FMUs may run on a Python
without numpy): the matrix exponential by scaling and squaring of its Taylor series."""

from __future__ import annotations

from collections.abc import Sequence

Matrix = list[list[float]]


def _product(a: Matrix, b: Matrix) -> Matrix:
    return [[sum(a[i][k] * b[k][j] for k in range(len(b))) for j in range(len(b[0]))]
            for i in range(len(a))]


def expm(a: Sequence[Sequence[float]]) -> Matrix:
    """e^A, accurate to round-off for the small, well-scaled matrices of one sample step."""
    n = len(a)
    norm = max(sum(abs(x) for x in row) for row in a)
    squarings = 0
    while norm > 0.5:
        norm /= 2.0
        squarings += 1
    scaled = [[x / 2.0**squarings for x in row] for row in a]
    result = [[float(i == j) for j in range(n)] for i in range(n)]
    term = [row[:] for row in result]
    for k in range(1, 20):  # ||A/2^s|| <= 1/2: the 20th term is below 1e-24
        term = [[x / k for x in row] for row in _product(term, scaled)]
        result = [[r + t for r, t in zip(rr, tr)] for rr, tr in zip(result, term)]
    for _ in range(squarings):
        result = _product(result, result)
    return result


def zoh(a: Sequence[Sequence[float]], b: Sequence[Sequence[float]],
        h: float) -> tuple[Matrix, Matrix]:
    """(Phi, Gamma) of x' = A x + B u with u held over h: x(h) = Phi x(0) + Gamma u."""
    n, m = len(a), len(b[0])
    block = [[h * x for x in a[i]] + [h * x for x in b[i]] for i in range(n)]
    block += [[0.0] * (n + m) for _ in range(m)]
    e = expm(block)
    return [row[:n] for row in e[:n]], [row[n:] for row in e[:n]]
