"""The IMPACT paper's section-3.4 workflow, as the paper writes it, run by IMPACT itself (in
its own environment, .venv-impact): prints the optimum as JSON.

Usage: python paper_pendulum.py WORKDIR   (WORKDIR holds pendulum.yaml, the model)
"""

import json
import os
import sys

os.chdir(sys.argv[1])
from impact import MPC, MultipleShooting  # noqa: E402

mpc = MPC(T=2.0)
pendulum = mpc.add_model("pendulum", "pendulum.yaml")
x_0 = mpc.parameter("x_0", pendulum.nx)
x_f = mpc.parameter("x_f", pendulum.nx)
Wt = mpc.parameter("Wt", 2)
mpc.add_objective(mpc.integral(Wt[0] * pendulum.F ** 2 + Wt[1] * pendulum.dtheta ** 2))
mpc.subject_to(mpc.at_t0(pendulum.x) == x_0)
mpc.subject_to(mpc.at_tf(pendulum.x) == x_f)
mpc.subject_to(-2 <= (pendulum.F <= 2))
# ipopt to 1e-12 with exact bounds: the optimum itself, not a solver's tolerance
mpc.solver("ipopt", {"print_time": False, "ipopt": {"print_level": 0, "sb": "yes", "tol": 1e-12,
                                                    "bound_relax_factor": 0}})
mpc.method(MultipleShooting(N=40, intg="rk"))
mpc.set_value(x_0, [0.5, 0, 0, 0])
mpc.set_value(x_f, [0, 0, 0, 0])
mpc.set_value(Wt, [1, 1])
solution = mpc.solve()
print(json.dumps({"objective": float(solution.value(mpc.objective))}))
