"""Random stage-structured problems for the C runtime's tests, and their dense solutions.

Nothing here uses impactc's runtime: the KKT systems are assembled densely with numpy and
solved directly (equality-constrained LQ), or handed to clarabel and piqp (inequalities).
"""

from __future__ import annotations

import shutil
import subprocess
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
RUNTIME = ROOT / "impactc" / "export" / "runtime"
STRICT = ["-std=c99", "-Wall", "-Wextra", "-pedantic", "-Werror"]
SANITIZE = ["-g", "-O1", "-fsanitize=address,undefined", "-fno-omit-frame-pointer",
            "-fno-sanitize-recover=undefined"]


def compile_program(source: Path, out: Path, sanitize: bool = True) -> Path:
    flags = SANITIZE if sanitize else ["-O2"]
    cc = shutil.which("cc") or "cc"
    result = subprocess.run([cc, *STRICT, *flags, f"-I{RUNTIME}", "-o", str(out), str(source),
                             "-lm"], capture_output=True, text=True)
    assert result.returncode == 0, result.stderr
    return out


@dataclass
class Stage:
    nx: int
    nu: int
    R: np.ndarray
    S: np.ndarray
    Q: np.ndarray
    r: np.ndarray
    q: np.ndarray
    A: np.ndarray | None = None
    B: np.ndarray | None = None
    b: np.ndarray | None = None
    Eu: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))
    Ex: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))
    e: np.ndarray = field(default_factory=lambda: np.zeros(0))

    @property
    def ne(self) -> int:
        return int(self.e.size)


def random_spd(rng: np.random.Generator, n: int, psd: bool = False) -> np.ndarray:
    M = rng.standard_normal((n, n))
    return M @ M.T + (0.0 if psd else 0.5) * np.eye(n)


def random_lq(rng: np.random.Generator, N: int, nx: int, nu: int, rows: list[int],
              terminal_rows: int = 0, x0_fixed: bool = True) -> list[Stage]:
    """Stages 0..N (the last without controls) with random convex costs and dynamics; rows[k]
    general equality rows at stage k; x_0 fixed by rows of stage 0 (if x0_fixed)."""
    stages = []
    for k in range(N + 1):
        u = nu if k < N else 0
        H = random_spd(rng, u + nx)
        s = Stage(nx, u, H[:u, :u], H[:u, u:], H[u:, u:], rng.standard_normal(u),
                  rng.standard_normal(nx))
        if k < N:
            s.A = np.eye(nx) + 0.3 * rng.standard_normal((nx, nx))
            s.B = rng.standard_normal((nx, u))
            s.b = 0.1 * rng.standard_normal(nx)
        n_rows = rows[k] + (terminal_rows if k == N else 0)
        Eu = rng.standard_normal((n_rows, u))
        Ex = rng.standard_normal((n_rows, nx))
        e = rng.standard_normal(n_rows)
        if k == 0 and x0_fixed:
            Eu = np.vstack([np.zeros((nx, u)), Eu])
            Ex = np.vstack([np.eye(nx), Ex])
            e = np.concatenate([-rng.standard_normal(nx), e])
        s.Eu, s.Ex, s.e = Eu, Ex, e
        stages.append(s)
    return stages


def lq_input(stages: list[Stage]) -> str:
    N = len(stages) - 1
    ne_max = max(1, max(s.ne for s in stages))
    words = [N, ne_max] + [s.nx for s in stages] + [s.nu for s in stages] + \
        [s.ne for s in stages]
    numbers: list[float] = []
    for k, s in enumerate(stages):
        for M in (s.R, s.S, s.Q):
            numbers += list(np.asarray(M).ravel(order="F"))
        numbers += list(s.r) + list(s.q)
        if k < N:
            numbers += list(s.A.ravel(order="F")) + list(s.B.ravel(order="F")) + list(s.b)
        for i in range(s.ne):
            numbers += list(s.Eu[i]) + list(s.Ex[i]) + [s.e[i]]
    return " ".join(str(w) for w in words) + "\n" + " ".join(repr(float(v)) for v in numbers)


def dense_lq(stages: list[Stage]) -> dict[str, list[np.ndarray]]:
    """The KKT system of the LQ problem, solved densely (least squares for the multipliers
    when the rows are dependent)."""
    sizes = [s.nu + s.nx for s in stages]
    offsets = np.concatenate([[0], np.cumsum(sizes)])
    n = int(offsets[-1])
    H, h = np.zeros((n, n)), np.zeros(n)
    rows, rhs = [], []
    for k, s in enumerate(stages):
        o, u = int(offsets[k]), s.nu
        H[o:o + u, o:o + u] = s.R
        H[o:o + u, o + u:o + sizes[k]] = s.S
        H[o + u:o + sizes[k], o:o + u] = s.S.T
        H[o + u:o + sizes[k], o + u:o + sizes[k]] = s.Q
        h[o:o + sizes[k]] = np.concatenate([s.r, s.q])
    for k, s in enumerate(stages[:-1]):  # A x + B u + b - x_next = 0
        o, on, nxt = int(offsets[k]), int(offsets[k + 1]), stages[k + 1]
        C = np.zeros((s.nx if nxt.nx else 0, n))
        C[:, o:o + s.nu] = s.B
        C[:, o + s.nu:o + sizes[k]] = s.A
        C[:, on + nxt.nu:on + sizes[k + 1]] = -np.eye(nxt.nx)
        rows.append(C)
        rhs.append(-s.b)
    for k, s in enumerate(stages):
        o = int(offsets[k])
        C = np.zeros((s.ne, n))
        C[:, o:o + s.nu] = s.Eu
        C[:, o + s.nu:o + sizes[k]] = s.Ex
        rows.append(C)
        rhs.append(-s.e)
    C = np.vstack(rows)
    d = np.concatenate(rhs)
    m = C.shape[0]
    K = np.block([[H, C.T], [C, np.zeros((m, m))]])
    sol = np.linalg.lstsq(K, np.concatenate([-h, d]), rcond=None)[0]
    z, y = sol[:n], sol[n:]
    out: dict[str, list[np.ndarray]] = {"u": [], "x": [], "lam": [], "mu": []}
    dyn = 0
    for k, s in enumerate(stages):
        o = int(offsets[k])
        out["u"].append(z[o:o + s.nu])
        out["x"].append(z[o + s.nu:o + sizes[k]])
        if k == 0:
            out["lam"].append(np.zeros(s.nx))
        else:
            out["lam"].append(y[dyn:dyn + s.nx])
            dyn += s.nx
    for s in stages:
        out["mu"].append(y[dyn:dyn + s.ne])
        dyn += s.ne
    out["residual"] = [np.linalg.norm(K @ sol - np.concatenate([-h, d]), np.inf)]
    return out


def parse_output(text: str) -> tuple[str, dict[str, list[np.ndarray]]]:
    lines = text.strip().splitlines()
    status = lines[0].split()[1]
    out: dict[str, list[np.ndarray]] = {"u": [], "x": [], "lam": [], "mu": []}
    for line in lines[1:]:
        words = line.split()
        out[words[0]].append(np.array([float(v) for v in words[1:]]))
    return status, out
