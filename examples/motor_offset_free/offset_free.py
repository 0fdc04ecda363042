"""The IMPACT paper's application (section 4): offset-free MPC of a DC motor, reproduced.

The controller is problems/motor.yaml solved by impactc. The plant differs from its model: a
lower gain (0.8 b) and Coulomb friction that the model does not have, and from t = 8 s an input
disturbance of 0.5 V. The offset-free MPC estimates the state and a constant input disturbance
with a Kalman filter on the disturbance-augmented discrete model, and a target selector (linear
equations) turns the reference and the estimated disturbance into x_s, u_s. As the model of
problems/motor.yaml has no disturbance input, the MPC decides the effective input u + d_hat
and the plant receives it minus the estimate d_hat. The plain MPC uses
the measured state and x_s = (reference, 0), u_s = 0, and shows an offset.

    python offset_free.py [--plot figure.png]
"""

from __future__ import annotations

import argparse
from dataclasses import dataclass
from pathlib import Path

import casadi as ca
import numpy as np

from impactc.pipeline import compile_nlp
from impactc.simulate.closed_loop import CasadiController

ROOT = Path(__file__).resolve().parents[2]
PROBLEM = ROOT / "problems" / "motor.yaml"
A_MODEL, B_MODEL = 12.5, 230.0
B_PLANT = 0.8 * B_MODEL  # the plant's gain differs from the model's
COULOMB = 20.0  # rad/s^2 of Coulomb friction, smoothed over 0.05 rad/s
DISTURBANCE, DISTURBANCE_FROM = 0.5, 8.0  # V, s
DURATION = 12.0


def reference(t: float) -> float:
    return -3.0 if 1.0 <= t <= 3.0 else 0.0


def plant_step(x: np.ndarray, u: float, dt: float, substeps: int = 10) -> np.ndarray:
    def f(s: np.ndarray) -> np.ndarray:
        friction = COULOMB * np.tanh(s[1] / 0.05)
        return np.array([s[1], -A_MODEL * s[1] + B_PLANT * u - friction])
    h = dt / substeps
    for _ in range(substeps):
        k1 = f(x)
        k2 = f(x + h / 2 * k1)
        k3 = f(x + h / 2 * k2)
        k4 = f(x + h * k3)
        x = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return x


def discrete_model(nlp) -> tuple[np.ndarray, np.ndarray]:
    """A, B of the controller's own discretization (its integrator over one sample)."""
    x, u = ca.MX.sym("x", 2), ca.MX.sym("u")
    ps0 = nlp.p_default[nlp.stage_index[:, 0]]
    xf = nlp.simulator(x, u, ca.DM(0, 1), ps0, 0, nlp.problem.horizon.value)[0]
    jac = ca.Function("linearization", [x, u], [ca.jacobian(xf, x), ca.jacobian(xf, u)])
    A, B = jac(0, 0)
    return np.array(A), np.array(B)


class KalmanFilter:
    """Steady-state Kalman filter on x+ = A x + B (u + d), d+ = d, y = theta."""

    def __init__(self, A: np.ndarray, B: np.ndarray):
        self.A = np.block([[A, B], [np.zeros((1, 2)), np.ones((1, 1))]])
        self.B = np.vstack([B, [[0.0]]])
        self.C = np.array([[1.0, 0.0, 0.0]])
        Q, R = np.diag([1e-8, 1e-4, 1e-3]), np.array([[1e-6]])
        P = np.eye(3)
        for _ in range(5000):
            P = self.A @ P @ self.A.T + Q
            K = P @ self.C.T @ np.linalg.inv(self.C @ P @ self.C.T + R)
            P = (np.eye(3) - K @ self.C) @ P
        self.K = K
        self.estimate = np.zeros(3)

    def update(self, u_previous: float, y: float) -> np.ndarray:
        predicted = self.A @ self.estimate + self.B[:, 0] * u_previous
        self.estimate = predicted + self.K[:, 0] * (y - self.C[0] @ predicted)
        return self.estimate


def target(A: np.ndarray, B: np.ndarray, d: float, r: float) -> tuple[np.ndarray, float]:
    """x_s, u_s with x_s = A x_s + B (u_s + d) and theta_s = r."""
    M = np.block([[np.eye(2) - A, -B], [np.array([[1.0, 0.0, 0.0]])]])
    solution = np.linalg.solve(M, np.concatenate([B[:, 0] * d, [r]]))
    return solution[:2], float(solution[2])


@dataclass
class Run:
    t: np.ndarray
    theta: np.ndarray
    v: np.ndarray
    reference: np.ndarray
    steady_state_error: float  # mean |theta - reference| over the last second
    failed_steps: int


ZOOM = 4.5  # seconds at the end of the run shown magnified: the disturbance and after


def run(offset_free: bool, duration: float = DURATION) -> Run:
    nlp = compile_nlp(PROBLEM)
    dt = nlp.problem.sample_time
    A, B = discrete_model(nlp)
    controller = CasadiController(nlp, nlp.p_default.copy())
    kf = KalmanFilter(A, B)
    x, u = np.zeros(2), 0.0
    steps = int(round(duration / dt))
    t = np.arange(steps) * dt
    theta, v, ref = np.zeros(steps), np.zeros(steps), np.zeros(steps)
    failed = 0
    for k in range(steps):
        r = reference(t[k])
        if offset_free:
            estimate = kf.update(u, x[0])
            d_hat = estimate[2]
            x_s, u_s = target(A, B, d_hat, r)
            measured = estimate[:2]
        else:
            d_hat = 0.0
            x_s, u_s, measured = np.array([r, 0.0]), 0.0, x
        # The controller's model has no disturbance input: it decides the effective input
        # u + d_hat, whose target is u_s + d_hat, and the plant gets that minus d_hat.
        controller.set_parameter("x_s", x_s)
        controller.set_parameter("u_s", u_s + d_hat)
        control, ok, _ = controller.step(measured)
        failed += not ok
        u = float(np.clip(control[0] - d_hat, -10.0, 10.0))  # the driver saturates at 10 V
        disturbance = DISTURBANCE if t[k] >= DISTURBANCE_FROM else 0.0
        theta[k], v[k], ref[k] = x[0], u, r
        x = plant_step(x, u + disturbance, dt)
    last = t >= duration - 1.0
    return Run(t, theta, v, ref, float(np.mean(np.abs(theta[last] - ref[last]))), failed)


def plot(runs: dict[str, Run], path: str) -> None:
    """Both loops on the whole run, and a zoom on the last seconds, where the offset (2.9e-2
    rad, invisible on the ±3 rad scale) and its removal show; the final errors in the legend."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, (top, zoom, bottom) = plt.subplots(3, 1, figsize=(8, 8),
                                            gridspec_kw={"height_ratios": [3, 2, 2]})
    first = next(iter(runs.values()))
    last = first.t >= first.t[-1] - ZOOM
    top.plot(first.t, first.reference, "k--", label="reference")
    zoom.axhline(0.0, color="k", linestyle="--", label="the reference (no error)")
    for label, r in runs.items():
        error = f"{label}: final error {r.steady_state_error:.1e} rad"
        top.plot(r.t, r.theta, label=label)
        zoom.plot(r.t[last], r.theta[last] - r.reference[last], label=error)
        bottom.plot(r.t, r.v, label=label)
    top.set_ylabel("theta [rad]")
    zoom.set_ylabel("theta - reference [rad]")
    zoom.set_title(f"the last {ZOOM:g} s, magnified", fontsize="medium")
    bottom.set_ylabel("v [V]")
    bottom.set_xlabel("t [s]")
    for ax in (top, zoom, bottom):
        ax.axvline(DISTURBANCE_FROM, color="grey", linewidth=0.8)
        ax.grid(True, alpha=0.3)
        ax.legend(loc="best", fontsize="small")
    top.set_title("DC motor: offset-free vs plain MPC (0.5 V input disturbance from t = 8 s)")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--plot", default="motor_offset_free.png")
    args = parser.parse_args()
    runs = {"offset-free MPC": run(True), "plain MPC": run(False)}
    for label, r in runs.items():
        print(f"{label:16s} steady-state error {r.steady_state_error:.2e} rad, "
              f"failed steps {r.failed_steps}")
    plot(runs, args.plot)
    print(f"figure written to {args.plot}")


if __name__ == "__main__":
    main()
