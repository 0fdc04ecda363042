"""Stage: export, the runtime's dense kernels (the register-blocked products of the Riccati
recursion, the four-column transposed product) against numpy, on every shape around the
blocks' edges: sizes 0 to 9 (full blocks, edges of 1 to 3, both), the chain's 15 and 18, all
four transpositions, alpha and beta, leading dimensions larger than the rows; the
product A x, with zero entries of x (skipped) and a NaN in A (it must show). Compiled
strictly, under ASan and UBSan."""

from __future__ import annotations

import itertools
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest
from c_programs import compile_runtime_program

from conftest import ROOT

pytestmark = [pytest.mark.c, pytest.mark.sanitize,
              pytest.mark.skipif(shutil.which("cc") is None, reason="no C compiler")]
SIZES = (0, 1, 2, 3, 4, 5, 7, 8, 9)


@pytest.fixture(scope="module", params=[(), ("IC_FIXED_NX=15",)], ids=["any", "large"])
def program(request: pytest.FixtureRequest, tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The kernels as any solver has them, and as one whose stages all have 15 states (the
    chain's), which takes the paths for large blocks (IC_LARGE_BLOCKS)"""
    return compile_runtime_program(ROOT / "tests" / "c" / "runtime" / "dense_check.c",
                                   tmp_path_factory.mktemp("dense") / "dense_check",
                                   defines=request.param)


def numbers(M: np.ndarray) -> str:
    return " ".join(repr(float(v)) for v in np.asarray(M).flatten(order="F"))


def run(program: Path, text: str) -> list[np.ndarray]:
    result = subprocess.run([str(program)], input=text, capture_output=True, text=True,
                            timeout=120)
    assert result.returncode == 0, result.stderr
    return [np.array([float(v) for v in line.split()]) for line in result.stdout.splitlines()]


def test_gemm_equals_numpy_on_every_edge(program: Path) -> None:
    rng = np.random.default_rng(7)
    shapes = [(m, n, k) for m, n, k in itertools.product(SIZES, SIZES, (0, 1, 3, 4, 6))]
    shapes += [(15, 18, 15), (18, 18, 15), (3, 15, 3), (15, 15, 3), (15, 15, 2), (9, 4, 2)]
    jobs, text = [], []
    for (m, n, k), (ta, tb) in itertools.product(shapes, itertools.product((0, 1), (0, 1))):
        alpha, beta = float(rng.choice([1.0, -1.0, 0.5])), float(rng.choice([0.0, 1.0, -2.0]))
        A = rng.standard_normal((k, m) if ta else (m, k))
        B = rng.standard_normal((n, k) if tb else (k, n))
        C = rng.standard_normal((m, n))
        want = alpha * (A.T if ta else A) @ (B.T if tb else B) + beta * C
        jobs.append(want)
        text.append(f"gemm {ta} {tb} {m} {n} {k} {alpha!r} {beta!r}\n{numbers(A)}\n"
                    f"{numbers(B)}\n{numbers(C)}\n")
    got = run(program, "".join(text))
    assert len(got) == len(jobs)
    for i, (g, want) in enumerate(zip(got, jobs, strict=True)):
        np.testing.assert_allclose(g, want.flatten(order="F"), rtol=1e-13, atol=1e-13,
                                   err_msg=f"case {i}")


def test_symmetric_update_is_symmetric_and_right(program: Path) -> None:
    """P += Qux'K with K = -Quu^-1 Qux (the Riccati recursion's rank-nu update): with large
    blocks only the lower triangle is summed and mirrored, every inner length unrolled or not."""
    rng = np.random.default_rng(9)
    text, wants = [], []
    for n, k in [(1, 1), (4, 2), (8, 3), (15, 3), (15, 1), (9, 2), (16, 5), (15, 0)]:
        Qux = rng.standard_normal((k, n))
        L = rng.standard_normal((k, k))
        Quu = L @ L.T + k * np.eye(k)
        K = -np.linalg.solve(Quu, Qux) if k else np.zeros((0, n))
        S = rng.standard_normal((n, n))
        P = S + S.T
        wants.append(P + Qux.T @ K)
        text.append(f"symmetric_add {n} {k}\n{numbers(Qux)}\n{numbers(K)}\n{numbers(P)}\n")
    got = run(program, "".join(text))
    for g, want in zip(got, wants, strict=True):
        n = want.shape[0]
        M = g.reshape((n, n), order="F")
        np.testing.assert_allclose(M, want, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(M, M.T, rtol=1e-14, atol=1e-14)


def test_symmetric_product_is_symmetric_and_right(program: Path) -> None:
    rng = np.random.default_rng(8)
    text, wants = [], []
    for n, k in [(1, 1), (3, 2), (5, 4), (7, 7), (8, 4), (9, 9), (12, 5), (18, 15), (13, 1)]:
        A = rng.standard_normal((k, n))
        L = rng.standard_normal((k, k))
        B = (L @ L.T) @ A   # P A, P symmetric: A'PA is symmetric
        wants.append(A.T @ B)
        text.append(f"symmetric {n} {k}\n{numbers(A)}\n{numbers(B)}\n")
    got = run(program, "".join(text))
    for g, want in zip(got, wants, strict=True):
        n = want.shape[0]
        M = g.reshape((n, n), order="F")
        np.testing.assert_array_equal(M, M.T)     # exactly: the upper is the lower's copy
        np.testing.assert_allclose(M, want, rtol=1e-12, atol=1e-12 * np.abs(want).max())


@pytest.mark.parametrize("op", ["gemv_t", "gemv_n"])
def test_matrix_vector_products_equal_numpy(program: Path, op: str) -> None:
    """A'x (four columns at a time) and A x (columns whose x is zero skipped)."""
    rng = np.random.default_rng(9)
    text, wants = [], []
    for m, n in itertools.product((0, 1, 4, 15), (0, 1, 2, 3, 4, 5, 6, 8, 9, 18)):
        alpha, beta = float(rng.choice([1.0, -1.0])), float(rng.choice([0.0, 1.0, 0.5]))
        A = rng.standard_normal((m, n))
        x, y = (rng.standard_normal(m), rng.standard_normal(n)) if op == "gemv_t" else \
            (rng.standard_normal(n), rng.standard_normal(m))
        if op == "gemv_n" and n >= 8:
            x[4:8] = 0.0  # zero entries, skipped
        if op == "gemv_n" and n >= 18:
            x[9] = 0.0    # a zero within four columns: they are not taken as a block
        wants.append(alpha * (A.T if op == "gemv_t" else A) @ x + beta * y)
        text.append(f"{op} {m} {n} {alpha!r} {beta!r}\n{numbers(A)}\n{numbers(x)}\n"
                    f"{numbers(y)}\n")
    got = run(program, "".join(text))
    for g, want in zip(got, wants, strict=True):
        np.testing.assert_allclose(g, want, rtol=1e-13, atol=1e-13)


@pytest.mark.parametrize("m", [3, 9])
def test_a_nan_in_a_used_column_reaches_the_product(program: Path, m: int) -> None:
    A, x = np.random.default_rng(10).standard_normal((m, 5)), np.ones(5)
    A[1, 2] = np.nan
    (got,) = run(program, f"gemv_n {m} 5 1.0 0.0\n{numbers(A)}\n{numbers(x)}\n"
                          f"{numbers(np.zeros(m))}\n")
    assert np.isnan(got[1]) and np.isfinite(np.delete(got, 1)).all()


@pytest.mark.parametrize("m", [3, 9])
def test_a_column_whose_x_is_zero_is_skipped_on_every_path(program: Path, m: int) -> None:
    """within four columns too: a NaN there stays out, as the plain loop keeps it out"""
    A, x = np.random.default_rng(11).standard_normal((m, 8)), np.ones(8)
    A[1, 2], x[2] = np.nan, 0.0
    (got,) = run(program, f"gemv_n {m} 8 1.0 0.0\n{numbers(A)}\n{numbers(x)}\n"
                          f"{numbers(np.zeros(m))}\n")
    np.testing.assert_allclose(got, A[:, x != 0] @ x[x != 0], rtol=1e-13, atol=1e-13)
