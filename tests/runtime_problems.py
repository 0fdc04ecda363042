"""Random stage-structured problems for the C runtime's tests, and their dense solutions.

Nothing here uses impactc's runtime: the KKT systems are assembled densely with numpy and
solved directly (equality-constrained LQ), or handed to clarabel and piqp (inequalities).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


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


@dataclass
class QpStage:
    nx: int
    nu: int
    ng: int
    R: np.ndarray
    S: np.ndarray
    Q: np.ndarray
    r: np.ndarray
    q: np.ndarray
    A: np.ndarray | None
    B: np.ndarray | None
    b: np.ndarray | None
    lb: np.ndarray  # nu + nx + ng entries: u's bounds, x's, the rows'
    ub: np.ndarray
    D: np.ndarray
    C: np.ndarray


def random_qp(rng: np.random.Generator, N: int, nx: int, nu: int, ng: int, width: float = 0.5,
              terminal: int = 0, x0_fixed: bool = True, psd: bool = False) -> list[QpStage]:
    """Random convex stage QPs with bounds of about +-width on u and on some x, general rows,
    a fixed x_0 (equal bounds) and `terminal` equality rows on x_N."""
    stages = []
    for k in range(N + 1):
        u = nu if k < N else 0
        g = ng + (terminal if k == N else 0)
        H = random_spd(rng, u + nx, psd)
        lb = np.full(u + nx + g, -np.inf)
        ub = np.full(u + nx + g, np.inf)
        lb[:u], ub[:u] = -width * rng.uniform(0.5, 1.5, u), width * rng.uniform(0.5, 1.5, u)
        some = rng.random(nx) < 0.4
        lb[u:u + nx][some] = -2 * width * rng.uniform(0.5, 1.5, some.sum())
        ub[u:u + nx][some] = 2 * width * rng.uniform(0.5, 1.5, some.sum())
        D, C = rng.standard_normal((g, u)), rng.standard_normal((g, nx))
        lb[u + nx:u + nx + ng] = -width * rng.uniform(1, 3, ng)
        ub[u + nx:u + nx + ng] = width * rng.uniform(1, 3, ng)
        # some entries bounded on one side only
        one_sided = np.zeros(u + nx + g, dtype=bool)
        one_sided[:u + nx + ng] = rng.random(u + nx + ng) < 0.25
        upper_only = rng.random(u + nx + g) < 0.5
        lb[one_sided & upper_only] = -np.inf
        ub[one_sided & ~upper_only] = np.inf
        if k == 0 and x0_fixed:
            lb[u:u + nx] = ub[u:u + nx] = 0.5 * rng.standard_normal(nx)
        if terminal and k == N:
            lb[u + nx + ng:] = ub[u + nx + ng:] = 0.1 * rng.standard_normal(terminal)
        A = np.eye(nx) + 0.3 * rng.standard_normal((nx, nx)) if k < N else None
        B = rng.standard_normal((nx, u)) if k < N else None
        b = 0.1 * rng.standard_normal(nx) if k < N else None
        stages.append(QpStage(nx, u, g, H[:u, :u], H[:u, u:], H[u:, u:],
                              rng.standard_normal(u), rng.standard_normal(nx), A, B, b, lb, ub,
                              D, C))
    return stages


def braking_qp(N: int = 20, h: float = 0.1, speed: float = -3.0, force: float = 10.0,
               wall: float = -0.5) -> list[QpStage]:
    """A double integrator (position, velocity; a force within +-force) that starts at 0
    heading for a wall at position `wall` with `speed`, its cost pulling it 1 beyond the wall:
    the solution brakes at full force and then rests on the wall, so that an active set from
    nothing joins force bounds and position bounds at once."""
    A, B = np.array([[1.0, h], [0.0, 1.0]]), np.array([[h * h / 2], [h]])
    stages = []
    for k in range(N + 1):
        u = 1 if k < N else 0
        lb, ub = np.full(u + 2, -np.inf), np.full(u + 2, np.inf)
        if u:
            lb[0], ub[0] = -force, force
        if k == 0:
            lb[u:] = ub[u:] = [0.0, speed]
        else:
            lb[u] = wall
        Q = np.diag([10.0, 0.1])
        last = k == N
        stages.append(QpStage(2, u, 0, 0.01 * np.eye(u), np.zeros((u, 2)), Q, np.zeros(u),
                              -Q @ np.array([wall - 1.0, 0.0]), None if last else A,
                              None if last else B, None if last else np.zeros(2), lb, ub,
                              np.zeros((0, u)), np.zeros((0, 2))))
    return stages


def qp_input(stages: list[QpStage]) -> str:
    N = len(stages) - 1
    words = [N] + [s.nx for s in stages] + [s.nu for s in stages] + [s.ng for s in stages]
    numbers: list[float] = []
    for k, s in enumerate(stages):
        for M in (s.R, s.S, s.Q):
            numbers += list(np.asarray(M).ravel(order="F"))
        numbers += list(s.r) + list(s.q)
        if k < N:
            numbers += list(s.A.ravel(order="F")) + list(s.B.ravel(order="F")) + list(s.b)
        numbers += list(s.lb) + list(s.ub)
        numbers += list(s.D.ravel(order="F")) + list(s.C.ravel(order="F"))

    def word(v: float) -> str:
        return "inf" if v == np.inf else "-inf" if v == -np.inf else repr(float(v))
    return " ".join(str(w) for w in words) + "\n" + " ".join(word(v) for v in numbers)


@dataclass
class DenseQp:
    P: np.ndarray
    c: np.ndarray
    A_eq: np.ndarray  # dynamics: B u + A x - x_next = -b
    b_eq: np.ndarray
    J: np.ndarray  # every entry's row (bounds and general rows)
    lb: np.ndarray
    ub: np.ndarray
    offsets: np.ndarray
    entries: list[tuple[int, int]]  # (stage, entry) of each row of J


def dense_qp(stages: list[QpStage]) -> DenseQp:
    sizes = [s.nu + s.nx for s in stages]
    offsets = np.concatenate([[0], np.cumsum(sizes)]).astype(int)
    n = int(offsets[-1])
    P, c = np.zeros((n, n)), np.zeros(n)
    A_rows, b_rows, J_rows, lbs, ubs, entries = [], [], [], [], [], []
    for k, s in enumerate(stages):
        o, u = offsets[k], s.nu
        P[o:o + u, o:o + u] = s.R
        P[o:o + u, o + u:o + u + s.nx] = s.S
        P[o + u:o + u + s.nx, o:o + u] = s.S.T
        P[o + u:o + u + s.nx, o + u:o + u + s.nx] = s.Q
        c[o:o + u + s.nx] = np.concatenate([s.r, s.q])
        if k + 1 < len(stages):
            on, nxt = offsets[k + 1], stages[k + 1]
            Ak = np.zeros((s.nx, n))
            Ak[:, o:o + u] = s.B
            Ak[:, o + u:o + u + s.nx] = s.A
            Ak[:, on + nxt.nu:on + nxt.nu + nxt.nx] = -np.eye(nxt.nx)
            A_rows.append(Ak)
            b_rows.append(-s.b)
        for e in range(s.nu + s.nx + s.ng):
            row = np.zeros(n)
            if e < u + s.nx:
                row[o + e] = 1.0
            else:
                row[o:o + u] = s.D[e - u - s.nx]
                row[o + u:o + u + s.nx] = s.C[e - u - s.nx]
            J_rows.append(row)
            lbs.append(s.lb[e])
            ubs.append(s.ub[e])
            entries.append((k, e))
    return DenseQp(P, c, np.vstack(A_rows), np.concatenate(b_rows), np.vstack(J_rows),
                   np.array(lbs), np.array(ubs), offsets, entries)


def solve_clarabel(qp: DenseQp) -> dict | None:
    """(z, dynamics multipliers, entry multipliers in CasADi's sign convention)."""
    import clarabel
    from scipy import sparse
    eq = np.isfinite(qp.lb) & (qp.lb == qp.ub)
    up = ~eq & np.isfinite(qp.ub)
    lo = ~eq & np.isfinite(qp.lb)
    rows = [qp.A_eq, qp.J[eq], qp.J[up], -qp.J[lo]]
    b = np.concatenate([qp.b_eq, qp.lb[eq], qp.ub[up], -qp.lb[lo]])
    cones = [clarabel.ZeroConeT(qp.A_eq.shape[0] + int(eq.sum())),
             clarabel.NonnegativeConeT(int(up.sum() + lo.sum()))]
    settings = clarabel.DefaultSettings()
    settings.verbose = False
    settings.tol_gap_abs = settings.tol_gap_rel = settings.tol_feas = 1e-12
    settings.tol_ktratio = 1e-10
    solver = clarabel.DefaultSolver(sparse.csc_matrix(np.triu(qp.P)), qp.c,
                                    sparse.csc_matrix(np.vstack(rows)), b, cones, settings)
    sol = solver.solve()
    if str(sol.status) != "Solved":
        return {"status": str(sol.status)}
    z = np.array(sol.z)
    m = qp.A_eq.shape[0]
    mu = np.zeros(qp.J.shape[0])
    mu[eq] = z[m:m + eq.sum()]
    rest = z[m + eq.sum():]
    mu[up] += rest[:up.sum()]
    mu[lo] -= rest[up.sum():]
    return {"status": "Solved", "x": np.array(sol.x), "dyn": z[:m], "mu": mu}


def solve_piqp(qp: DenseQp) -> dict | None:
    import piqp
    from scipy import sparse
    eq = np.isfinite(qp.lb) & (qp.lb == qp.ub)
    A = np.vstack([qp.A_eq, qp.J[eq]])
    b = np.concatenate([qp.b_eq, qp.lb[eq]])
    ineq = ~eq & (np.isfinite(qp.lb) | np.isfinite(qp.ub))
    solver = piqp.SparseSolver()
    solver.settings.verbose = False
    solver.settings.eps_abs = solver.settings.eps_rel = 1e-12
    solver.setup(sparse.csc_matrix(qp.P), qp.c, sparse.csc_matrix(A), b,
                 sparse.csc_matrix(qp.J[ineq]), qp.lb[ineq], qp.ub[ineq])
    status = solver.solve()
    if status != piqp.PIQP_SOLVED:
        return {"status": status.name}
    r = solver.result
    m = qp.A_eq.shape[0]
    mu = np.zeros(qp.J.shape[0])
    mu[eq] = np.array(r.y)[m:]
    mu[ineq] = np.array(r.z_u) - np.array(r.z_l)
    return {"status": "Solved", "x": np.array(r.x), "dyn": np.array(r.y)[:m], "mu": mu}


def qp_stationarity(qp: DenseQp, x: np.ndarray, dyn: np.ndarray, mu: np.ndarray) -> float:
    return float(np.abs(qp.P @ x + qp.c + qp.A_eq.T @ dyn + qp.J.T @ mu).max())


def parse_qp_output(text: str) -> dict[str, dict]:
    solves: dict[str, dict] = {}
    current: dict = {}
    for line in text.strip().splitlines():
        words = line.split()
        if words[0] == "solve":
            current = {"status": int(words[3]), "ipm": int(words[5]), "as": int(words[7]),
                       "back": int(words[9]), "checks": int(words[11]),
                       "factored": int(words[13]), "kept": int(words[15]), "u": [], "x": [],
                       "lam": [], "mu": []}
            solves[words[1]] = current
        else:
            current[words[0]].append(np.array([float(v) for v in words[1:]]))
    return solves
