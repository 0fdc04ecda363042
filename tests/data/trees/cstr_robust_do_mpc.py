"""How tests/test_scenario_tree.py's DO_MPC numbers were made: do-mpc's CSTR example
(examples/CSTR: its model, its template_mpc's settings) with its robust multi-stage MPC, the
first step's optimum from x0. Needs do-mpc, which is not a dependency of impactc (pip install
do-mpc in a separate environment); run as `python cstr_robust_do_mpc.py [n_robust]`. ipopt's
tolerance is tightened and its bound relaxation turned off (do-mpc's own default lets the
slacks reach -1e-8, which moves the objective by 2e-5)."""
import json
import sys

import casadi as ca
import do_mpc
import numpy as np


def model():
    m = do_mpc.model.Model("continuous")
    C_a, C_b, T_R, T_K = (m.set_variable("_x", n) for n in ("C_a", "C_b", "T_R", "T_K"))
    F, Q_dot = m.set_variable("_u", "F"), m.set_variable("_u", "Q_dot")
    alpha, beta = m.set_variable("_p", "alpha"), m.set_variable("_p", "beta")
    K0_ab, K0_bc, K0_ad = 1.287e12, 1.287e12, 9.043e9
    E_A_ab, E_A_bc, E_A_ad = 9758.3, 9758.3, 8560.0
    H_R_ab, H_R_bc, H_R_ad = 4.2, -11.0, -41.85
    Rou, Cp, Cp_k, A_R, V_R, m_k, T_in, K_w = 0.9342, 3.01, 2.0, 0.215, 10.01, 5.0, 130.0, 4032.0
    C_A0 = (5.7 + 4.5) / 2.0
    m.set_expression("T_dif", T_R - T_K)
    K_1 = beta * K0_ab * ca.exp(-E_A_ab / (T_R + 273.15))
    K_2 = K0_bc * ca.exp(-E_A_bc / (T_R + 273.15))
    K_3 = K0_ad * ca.exp(-alpha * E_A_ad / (T_R + 273.15))
    m.set_rhs("C_a", F * (C_A0 - C_a) - K_1 * C_a - K_3 * C_a**2)
    m.set_rhs("C_b", -F * C_b + K_1 * C_a - K_2 * C_b)
    m.set_rhs("T_R", (K_1 * C_a * H_R_ab + K_2 * C_b * H_R_bc + K_3 * C_a**2 * H_R_ad)
              / (-Rou * Cp) + F * (T_in - T_R) + K_w * A_R * (T_K - T_R) / (Rou * Cp * V_R))
    m.set_rhs("T_K", (Q_dot + K_w * A_R * (T_R - T_K)) / (m_k * Cp_k))
    m.setup()
    return m


def controller(m, n_robust):
    mpc = do_mpc.controller.MPC(m)
    mpc.set_param(n_horizon=20, n_robust=n_robust, open_loop=0, t_step=0.005,
                  state_discretization="collocation", collocation_type="radau",
                  collocation_deg=2, collocation_ni=1, store_full_solution=True,
                  nlpsol_opts={"ipopt.print_level": 0, "print_time": 0, "ipopt.tol": 1e-12,
                               "ipopt.sb": "yes", "ipopt.bound_relax_factor": 0.0})
    mpc.scaling["_x", "T_R"] = 100
    mpc.scaling["_x", "T_K"] = 100
    mpc.scaling["_u", "Q_dot"] = 2000
    mpc.scaling["_u", "F"] = 100
    x = m.x
    mpc.set_objective(mterm=(x["C_b"] - 0.6)**2, lterm=(x["C_b"] - 0.6)**2)
    mpc.set_rterm(F=0.1, Q_dot=1e-3)
    for side, name, value in (("lower", "C_a", 0.1), ("lower", "C_b", 0.1),
                              ("lower", "T_R", 50), ("lower", "T_K", 50),
                              ("upper", "C_a", 2), ("upper", "C_b", 2), ("upper", "T_K", 140)):
        mpc.bounds[side, "_x", name] = value
    mpc.bounds["lower", "_u", "F"] = 5
    mpc.bounds["lower", "_u", "Q_dot"] = -8500
    mpc.bounds["upper", "_u", "F"] = 100
    mpc.bounds["upper", "_u", "Q_dot"] = 0.0
    mpc.set_nl_cons("T_R", x["T_R"], ub=140, soft_constraint=True, penalty_term_cons=1e2)
    mpc.set_uncertainty_values(alpha=np.array([1., 1.05, 0.95]), beta=np.array([1., 1.1, 0.9]))
    mpc.setup()
    return mpc


def main(n_robust: int) -> dict:
    m = model()
    mpc = controller(m, n_robust)
    x0 = np.array([0.8, 0.5, 134.14, 130.0]).reshape(-1, 1)
    mpc.x0 = x0
    mpc.set_initial_guess()
    u0 = mpc.make_step(x0)
    stats = mpc.solver_stats
    objective = ca.Function("f", [mpc.nlp["x"], mpc.nlp["p"]], [mpc.nlp["f"]])(
        mpc.opt_x_num, mpc.opt_p_num)
    opt = mpc.opt_x_num_unscaled
    return {"n_robust": n_robust, "u0": np.ravel(u0).tolist(), "objective": float(objective),
            "status": stats["return_status"],
            # (the slacks of the scenarios at k = 0 but the first are unused: do-mpc's dummies)
            "largest_slack": max(float(opt["_eps", k, s]) for k in range(20)
                                 for s in range(9 ** min(k, n_robust))),
            "C_b_N": [float(opt["_x", 20, s, -1][1]) for s in range(9 ** n_robust)],
            "do_mpc": do_mpc.__version__, "casadi": ca.__version__}

if __name__ == "__main__":
    print(json.dumps(main(int(sys.argv[1]) if len(sys.argv) > 1 else 1), indent=1))
