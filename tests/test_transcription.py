"""Stage: transcription and solve. Every example's optimum equals an independent reference.

The references (tests/reference_ocp.py) restate each example's model and objective by hand in
Python and transcribe them with CasADi's Opti, solved by ipopt to 1e-12.
"""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest
import reference_ocp as ref

from impactc.frontend.overrides import Overrides
from impactc.frontend.problem import SolverConfig
from impactc.pipeline import compile_nlp
from impactc.solve.solver import Solver

from conftest import ROOT, examples

REL = 1e-6


def motor(N: int = 50) -> ref.Ocp:
    Q = np.diag([100.0, 1.0])
    xs = np.array([-3.0, 0.0])
    return ref.Ocp(
        nx=2, nu=1, N=N, T=0.1666,
        ode=lambda x, u, z, t: ca.vertcat(x[1], -12.5 * x[1] + 230 * u),
        integral=lambda x, u, z, t: (x - xs).T @ Q @ (x - xs) + 0.01 * u ** 2,
        terminal=lambda x, T: (x - xs).T @ Q @ (x - xs),
        x0=[0, 0], u_bounds=(-10, 10))


def pendulum_ode(x, F, mcart, m, L, g):
    th, dp, dth = x[1], x[2], x[3]
    den = mcart + m * ca.sin(th) ** 2
    ddpos = (F - m * L * ca.sin(th) * dth ** 2 + m * g * ca.sin(th) * ca.cos(th)) / den
    ddth = (F * ca.cos(th) - m * L * ca.sin(th) * ca.cos(th) * dth ** 2
            + (mcart + m) * g * ca.sin(th)) / (L * den)
    return ca.vertcat(dp, dth, ddpos, ddth)


def pendulum(N: int = 40) -> ref.Ocp:
    return ref.Ocp(
        nx=4, nu=1, N=N, T=2.0,
        ode=lambda x, u, z, t: pendulum_ode(x, u, 0.5, 1.0, 2.0, 9.81),
        integral=lambda x, u, z, t: u ** 2 + x[3] ** 2,
        x0=[0.5, 0, 0, 0], xf={0: 0, 1: 0, 2: 0, 3: 0}, u_bounds=(-2, 2))


def cart_pendulum(N: int = 40) -> ref.Ocp:
    # the same physics as pendulum (mcart + m - m cos^2 = mcart + m sin^2), in its own file
    Q = np.array([10, 10, 0.1, 0.1])
    return ref.Ocp(
        nx=4, nu=1, N=N, T=2.0,
        ode=lambda x, u, z, t: pendulum_ode(x, u, 0.5, 1.0, 2.0, 9.81),
        integral=lambda x, u, z, t: ca.sumsqr(np.sqrt(Q) * x) + 0.01 * u ** 2,
        terminal=lambda x, T: 10 * ca.sumsqr(x),
        x0=[0, 0.3, 0, 0], u_bounds=(-20, 20), path=[(lambda x, u: x[0], -1, 1, False, True)],
        x_guess=lambda k: [0, 0.3 - 0.3 * k / N, 0, 0])


def min_time(N: int = 20) -> ref.Ocp:
    return ref.Ocp(
        nx=2, nu=1, N=N, T=None, ode=lambda x, u, z, t: ca.vertcat(x[1], u),
        terminal=lambda x, T: T, x0=[0, 0], xf={0: 1, 1: 0}, u_bounds=(-1, 1),
        T_bounds=(0.1, 10, 1.5), x_guess=lambda k: [k / N, 0.5])


THETA_REF = [0, 0, 0, 0, 0, -0.5, -1, -1.5, -2, -2.5] + [-3] * 11


def tracking(N: int = 20) -> ref.Ocp:
    return ref.Ocp(
        nx=2, nu=1, N=N, T=0.2, ode=lambda x, u, z, t: ca.vertcat(x[1], -12.5 * x[1] + 230 * u),
        stage_sum=lambda x, u, z, k: 100 * (x[0] - THETA_REF[k]) ** 2 + 0.01 * u ** 2,
        terminal=lambda x, T: 100 * (x[0] - THETA_REF[N]) ** 2,
        x0=[0, 0], u_bounds=(-10, 10), path=[(lambda x, u: x[1], -50, 50, False, True)])


def dae_ode(x, u, z, t):
    xc, px, py, vc, vx, vy = (x[i] for i in range(6))
    rx = px - xc
    return ca.vertcat(vc, vx, vy, (u + z * rx) / 1.0, -z * rx / 0.5, -z * py / 0.5 - 9.81)


def dae_alg(x, u, z, t):
    xc, px, py, vc, vx, vy = (x[i] for i in range(6))
    rx = px - xc
    ax, ay, ac = -z * rx / 0.5, -z * py / 0.5 - 9.81, (u + z * rx) / 1.0
    return rx * (ax - ac) + py * ay + (vx - vc) ** 2 + vy ** 2


def cart_pendulum_dae(N: int = 20) -> ref.Ocp:
    goal = np.array([0.5, 0.5, -1, 0, 0, 0])
    return ref.Ocp(
        nx=6, nu=1, nz=1, N=N, T=2.0, ode=dae_ode, alg=dae_alg,
        integral=lambda x, u, z, t: u ** 2 + 10 * ca.sumsqr(x - goal),
        terminal=lambda x, T: 100 * ca.sumsqr(x - goal), x0=[0, 0, -1, 0, 0, 0],
        u_bounds=(-5, 5), z_guess=4.905,
        x_guess=lambda k: [0.5 * k / N, 0.5 * k / N, -1, 0, 0, 0])


def obstacle(N: int = 40) -> ref.Ocp:
    center, radius = np.array([0.45, 0.55]), 0.2
    return ref.Ocp(
        nx=3, nu=2, N=N, T=None,
        ode=lambda x, u, z, t: ca.vertcat(u[0] * ca.cos(x[2]), u[0] * ca.sin(x[2]), u[1]),
        stage_sum=lambda x, u, z, k: 1e-3 * (u[0] ** 2 + u[1] ** 2),
        terminal=lambda x, T: T, x0=[0, 0, 0.7854], xf={0: 1, 1: 1},
        path=[(lambda x, u: u[0], 0, 1, True, False), (lambda x, u: u[1], -3, 3, True, False),
              (lambda x, u: (x[0] - center[0]) ** 2 + (x[1] - center[1]) ** 2, radius ** 2,
               ca.inf, False, True)],
        T_bounds=(0.5, 10, 2), x_guess=lambda k: [k / N, k / N, 0.7854], u_guess=[0.8, 0])


def cart_pendulum_mpc(N: int = 40) -> ref.Ocp:
    Q = np.array([10, 10, 0.1, 0.1])
    return ref.Ocp(
        nx=4, nu=1, N=N, T=2.0,
        ode=lambda x, u, z, t: pendulum_ode(x, u, 0.5, 1.0, 2.0, 9.81),
        integral=lambda x, u, z, t: ca.sumsqr(np.sqrt(Q) * x) + 0.05 * u ** 2,
        x0=[0, 0.25, 0, 0], xf={0: 0, 1: 0, 2: 0, 3: 0}, u_bounds=(-20, 20),
        path=[(lambda x, u: x[0], -1, 1, False, True)])


def swingup(N: int = 40) -> ref.Ocp:
    return ref.Ocp(
        nx=4, nu=1, N=N, T=4.0,
        ode=lambda x, u, z, t: pendulum_ode(x, u, 0.5, 1.0, 2.0, 9.81),
        integral=lambda x, u, z, t: 1e-2 * u ** 2 + ca.sumsqr(x),
        x0=[0, 3.14159265, 0, 0], xf={0: 0, 1: 0, 2: 0, 3: 0}, u_bounds=(-25, 25),
        path=[(lambda x, u: x[0], -1.5, 1.5, False, True)],
        x_guess=lambda k: [0, 3.14159265 * (1 - k / N), 0, 0])


def race_car_ode(x, u):
    s, n, alpha, speed = (x[i] for i in range(4))
    kappa = 0.6 * ca.sin(0.8 * s)
    sdot = speed * ca.cos(alpha) / (1 - n * kappa)
    return ca.vertcat(sdot, speed * ca.sin(alpha), speed * ca.tan(u[1]) / 0.5 - kappa * sdot,
                      u[0])


def race_car(N: int = 100) -> ref.Ocp:
    return ref.Ocp(
        nx=4, nu=2, N=N, T=3.0, ode=lambda x, u, z, t: race_car_ode(x, u),
        integral=lambda x, u, z, t: 0.05 * u[0] ** 2 + 0.5 * u[1] ** 2,
        terminal=lambda x, T: -x[0], x0=[0, 0, 0, 1],
        path=[(lambda x, u: x[1], -0.35, 0.35, False, True),
              (lambda x, u: u[0], -4, 4, True, False), (lambda x, u: u[1], -0.6, 0.6, True, False),
              (lambda x, u: x[3], 0, ca.inf, False, True),
              (lambda x, u: x[3] - (3 - 1.5 * ca.exp(-(x[0] - 4) ** 2)), -ca.inf, 0, False, True)],
        x_guess=lambda k: [6 * k / N, 0, 0, 2])


def mass_spring_step(x, F, h, k=4.0, m=0.5):
    """Semi-implicit Euler of two masses and springs, written apart from the problem file."""
    p1, v1, p2, v2 = (x[i] for i in range(4))
    v1n = v1 + h * (-2 * k * p1 + k * p2) / m
    v2n = v2 + h * (k * p1 - k * p2 + F) / m
    return ca.vertcat(p1 + h * v1n, v1n, p2 + h * v2n, v2n)


def mass_spring(N: int = 40) -> ref.Ocp:
    return ref.Ocp(
        nx=4, nu=1, N=N, T=4.0, ode=None, discrete=mass_spring_step,
        stage_sum_h=lambda x, u, h: h * (ca.sumsqr(x) + 0.1 * u ** 2),
        terminal=lambda x, T: 10 * ca.sumsqr(x), x0=[1, 0, 1, 0], u_bounds=(-2, 2),
        rate_cost=lambda u, previous: 0.5 * (u - previous) ** 2, rate_bounds=(-0.2, 0.2))


def chain_ode(x, u):
    D, L, m, g = 1.0, 0.033, 0.033, 9.81
    p = [ca.DM.zeros(3), x[0:3], x[3:6], x[6:9]]
    f = [D * (1 - L / ca.norm_2(p[i + 1] - p[i])) * (p[i + 1] - p[i]) for i in range(3)]
    gravity = ca.vertcat(0, 0, g)
    return ca.vertcat(x[9:12], x[12:15], u, (f[1] - f[0]) / m - gravity,
                      (f[2] - f[1]) / m - gravity)


CHAIN_REST = np.array([0.329904996432, 0, -0.347668029603, 0.670095003568, 0,
                       -0.347668029603, 1, 0, 0, 0, 0, 0, 0, 0, 0])


def chain(N: int = 40) -> ref.Ocp:
    return ref.Ocp(
        nx=15, nu=3, N=N, T=8.0, ode=lambda x, u, z, t: chain_ode(x, u),
        integral=lambda x, u, z, t: (25 * ca.sumsqr(x[0:9] - CHAIN_REST[0:9])
                                     + ca.sumsqr(x[9:15]) + 0.1 * ca.sumsqr(u)),
        x0=[0.25, 0.15, -0.30, 0.60, 0.25, -0.25, 0.9, 0.3, 0.1, 0, 0, 0, 0, 0, 0],
        u_bounds=(-1, 1),
        path=[(lambda x, u: x[1], -0.05, ca.inf, False, True),
              (lambda x, u: x[4], -0.05, ca.inf, False, True)],
        x_guess=lambda k: [0.33, 0, -0.35, 0.67, 0, -0.35, 1] + [0] * 8)


REFERENCES = {"motor": motor, "pendulum": pendulum, "cart_pendulum": cart_pendulum,
              "min_time": min_time, "tracking": tracking, "cart_pendulum_dae": cart_pendulum_dae,
              "obstacle": obstacle, "cart_pendulum_mpc": cart_pendulum_mpc, "swingup": swingup,
              "race_car": race_car, "chain": chain,
              "mass_spring": mass_spring}


def test_every_example_has_a_reference() -> None:
    assert {p.stem for p in (ROOT / "problems").glob("*.yaml")} == set(REFERENCES)


def solve_impactc(name: str, **overrides):
    solver = overrides.pop("solver", None)
    nlp = compile_nlp(ROOT / "problems" / f"{name}.yaml", Overrides(**overrides))
    config = SolverConfig(*solver) if solver else None
    result = Solver(nlp, config).solve()
    assert result.success, result.status
    return nlp, result


def assert_same_objective(got: float, expected: float, rel: float = REL) -> None:
    assert got == pytest.approx(expected, rel=rel, abs=rel), (got, expected)


# the longest solves of each test below run in `make test`, not in `make test-fast`
SLOW_IN_FAST = {"cart_pendulum", ("cart_pendulum", "multiple_shooting", "rk4"), ("pendulum", 40)}


def slow_if_long(*values):
    key = values[0] if len(values) == 1 else values
    return pytest.param(*values, marks=[pytest.mark.slow] if key in SLOW_IN_FAST else [])


@pytest.mark.parametrize("name", [n if not isinstance(n, str) else slow_if_long(n)
                                  for n in examples(sorted(REFERENCES))])
def test_file_as_written_matches_reference(name: str) -> None:
    nlp, result = solve_impactc(name)
    method = "collocation" if nlp.method.integrator == "collocation" else nlp.method.integrator
    expected, X, _ = ref.solve(REFERENCES[name](), method=method, steps=nlp.method.steps,
                               degree=nlp.method.degree, scheme=nlp.method.scheme)
    assert_same_objective(result.objective, expected)


SHOOTING = ["multiple_shooting", "single_shooting"]
ODE_PROBLEMS = ["motor", "pendulum", "cart_pendulum", "min_time", "tracking"]


# single shooting of the unstable cart pendulum is a long solve
LONG = {("cart_pendulum", "single_shooting")}


@pytest.mark.parametrize("name, method, integrator", [
    pytest.param(n, m, i, marks=[pytest.mark.slow] if (n, m) in LONG or (n, m, i) in SLOW_IN_FAST
                 else [])
    for n in ODE_PROBLEMS for m in SHOOTING for i in ("rk4", "euler")])
def test_shooting_matches_reference(name: str, method: str, integrator: str) -> None:
    if name == "cart_pendulum" and method == "single_shooting":
        # from the default start, single shooting of this unstable system finds another
        # local optimum: start it from the multiple-shooting controls instead
        _, ms = solve_impactc(name, integrator=integrator, solver=("ipopt",))
        nlp = compile_nlp(ROOT / "problems" / f"{name}.yaml",
                          Overrides(method=method, integrator=integrator))
        result = Solver(nlp, SolverConfig("ipopt")).solve(w0=nlp.pack(U=ms.U))
    else:
        nlp, result = solve_impactc(name, method=method, integrator=integrator,
                                    solver=("ipopt",))
    expected, _, _ = ref.solve(REFERENCES[name](), method=integrator, steps=nlp.method.steps)
    assert_same_objective(result.objective, expected)


@pytest.mark.parametrize("scheme, degree", [("radau", 3), ("legendre", 3), ("radau", 2),
                                            ("legendre", 4)])
@pytest.mark.parametrize("name", ["motor", "pendulum", "min_time", "cart_pendulum_dae"])
def test_direct_collocation_matches_reference(name: str, scheme: str, degree: int) -> None:
    N = 12
    nlp = compile_nlp(ROOT / "problems" / f"{name}.yaml",
                      Overrides(method="direct_collocation", N=N))
    nlp = _with_collocation(nlp, scheme, degree)
    result = Solver(nlp, SolverConfig("ipopt")).solve()
    assert result.success, result.status
    expected, _, _ = ref.solve(REFERENCES[name](N), method="collocation", degree=degree,
                               scheme=scheme)
    assert_same_objective(result.objective, expected)


def _with_collocation(nlp, scheme: str, degree: int):
    from dataclasses import replace

    from impactc.transcription import transcribe
    return transcribe(nlp.problem, replace(nlp.method, scheme=scheme, degree=degree))


@pytest.mark.parametrize("name", [pytest.param(n, marks=[pytest.mark.slow] if (
    n, "single_shooting") in LONG else []) for n in ODE_PROBLEMS])
def test_multiple_and_single_shooting_have_the_same_optimum(name: str) -> None:
    _, ms = solve_impactc(name, method="multiple_shooting", solver=("ipopt",))
    ss_nlp = compile_nlp(ROOT / "problems" / f"{name}.yaml",
                         Overrides(method="single_shooting"))
    # single shooting of the unstable pendulum needs a start near the optimum (from the
    # controls only: its states are not decision variables)
    start = ss_nlp.pack(U=ms.U, T=ms.T) if name == "cart_pendulum" else None
    ss = Solver(ss_nlp, SolverConfig("ipopt")).solve(w0=start)
    assert ss.success
    assert_same_objective(ss.objective, ms.objective)
    np.testing.assert_allclose(ss.X, ms.X, atol=1e-5)


def test_rk4_steps_match_reference() -> None:
    _, result = solve_impactc("motor", N=10, solver=("ipopt",))
    nlp = compile_nlp(ROOT / "problems" / "motor.yaml", Overrides(N=10))
    from dataclasses import replace

    from impactc.transcription import transcribe
    nlp3 = transcribe(nlp.problem, replace(nlp.method, steps=3))
    got = Solver(nlp3, SolverConfig("ipopt")).solve().objective
    expected, _, _ = ref.solve(motor(10), method="rk4", steps=3)
    assert_same_objective(got, expected)
    assert abs(got - result.objective) > 1e-6  # steps change the discretization


def test_min_time_double_integrator_gives_T_2() -> None:
    _, result = solve_impactc("min_time")
    assert result.T == pytest.approx(2.0, rel=1e-6)
    assert result.X[0, -1] == pytest.approx(1.0, abs=1e-8)
    assert result.U[0, 0] == pytest.approx(1.0, abs=1e-6)
    assert result.U[0, -1] == pytest.approx(-1.0, abs=1e-6)


def test_dae_cart_pendulum_solves_with_consistent_algebraic_states() -> None:
    nlp, result = solve_impactc("cart_pendulum_dae")
    for k in range(nlp.N + 1):
        x, u, z = result.X[:, k], result.U[:, min(k, nlp.N - 1)], result.Z[0, k]
        assert abs(float(dae_alg(x, u[0], z, 0))) < 1e-7
    assert result.X[0, -1] == pytest.approx(0.5, abs=0.05)


def test_stage_form_places_grid_point_N_with_a_control_in_the_last_interval() -> None:
    """cart_pendulum_dae's algebraic equation at k = N uses the control of the last interval:
    z_N and that row sit in stage N - 1; x_N alone is left to stage N."""
    from impactc.pipeline import load_problem, stages_of
    ocp = stages_of(load_problem(ROOT / "problems" / "cart_pendulum_dae.yaml"))
    last_interval, last = ocp.stage(ocp.N - 1), ocp.stage(ocp.N)
    assert last_interval.block("z_next") is not None and last_interval.row_labels == ("alg",
                                                                                     "alg")
    assert last.nu == 0 and last.ng == 0 and last.nx == 6
    assert len({ocp.class_of[k] for k in range(1, ocp.N - 1)}) == 1  # one middle class
    assert "class last_interval: stages 19" in ocp.dump()


def test_stage_form_of_a_free_end_time_is_a_state() -> None:
    from impactc.pipeline import load_problem, stages_of
    ocp = stages_of(load_problem(ROOT / "problems" / "min_time.yaml"))
    for k in (0, 5, ocp.N):
        assert ocp.stage(k).block("T") is not None
    lbx, ubx, *_ = ocp.stage(0).bounds(ocp.stage_parameters(0, ocp.p_default))
    assert float(lbx[2]) == 0.1 and float(ubx[2]) == 10  # T's bounds at k = 0
    assert np.all(np.array(lbx[:2]) == 0) and np.all(np.array(ubx[:2]) == 0)  # x(0) == 0


# ---- impactc_sqp: impactc's own SQP, compiled once per problem, called through its bindings ----

@pytest.mark.c
@pytest.mark.parametrize("name", sorted(REFERENCES))
def test_impactc_sqp_reaches_the_reference_optimum(name: str) -> None:
    nlp = compile_nlp(ROOT / "problems" / f"{name}.yaml", Overrides(solver="impactc_sqp"))
    result = Solver(nlp).solve()
    assert result.solver == "impactc_sqp" and result.success, (result.status, result.residuals)
    method = "collocation" if nlp.method.integrator == "collocation" else nlp.method.integrator
    expected, _, _ = ref.solve(REFERENCES[name](), method=method, steps=nlp.method.steps,
                               degree=nlp.method.degree, scheme=nlp.method.scheme)
    assert_same_objective(result.objective, expected)


@pytest.mark.c
@pytest.mark.parametrize("name", ["motor", "pendulum", "min_time", "cart_pendulum_dae"])
def test_impactc_sqp_on_direct_collocation_reaches_the_reference(name: str) -> None:
    N = 12
    nlp = compile_nlp(ROOT / "problems" / f"{name}.yaml",
                      Overrides(method="direct_collocation", N=N, solver="impactc_sqp"))
    result = Solver(nlp).solve()
    assert result.solver == "impactc_sqp" and result.success, (result.status, result.residuals)
    expected, _, _ = ref.solve(REFERENCES[name](N), method="collocation",
                               degree=nlp.method.degree, scheme=nlp.method.scheme)
    assert_same_objective(result.objective, expected)


@pytest.mark.parametrize("name, N", [slow_if_long(*case) for case in
                                     [("motor", 8), ("pendulum", 40), ("cart_pendulum_dae", 8)]])
def test_direct_collocation_with_finite_elements_matches_reference(name: str, N: int) -> None:
    """`steps` in direct_collocation: several collocation elements per control interval (the
    pendulum needs 40 intervals to reach its terminal state with its bounded force)."""
    from dataclasses import replace

    from impactc.transcription import transcribe
    nlp = compile_nlp(ROOT / "problems" / f"{name}.yaml",
                      Overrides(method="direct_collocation", N=N))
    two = transcribe(nlp.problem, replace(nlp.method, steps=2))
    result = Solver(two, SolverConfig("ipopt")).solve()
    assert result.success, result.status
    expected, _, _ = ref.solve(REFERENCES[name](N), method="collocation", steps=2,
                               degree=two.method.degree, scheme=two.method.scheme)
    one, _, _ = ref.solve(REFERENCES[name](N), method="collocation", steps=1,
                          degree=two.method.degree, scheme=two.method.scheme)
    assert_same_objective(result.objective, expected, rel=1e-8)
    assert abs(expected - one) > 1e-10 * abs(one)  # the elements change the discretization
