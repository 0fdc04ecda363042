"""IMPACT's export of motor or cart_pendulum, built and timed (run in IMPACT's own venv).

Usage: python bench_impact.py PROBLEM WORKDIR STEPS  -> one JSON line on stdout.
IMPACT needs the initial-state parameter to be called x_current and weights as vectors.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path

import casadi as cs
from impact import MPC, MultipleShooting

HERE = Path(__file__).resolve().parent
MODELS = {
    "motor": ("differential_states: [{name: theta}, {name: omega}]\ncontrols: [{name: v}]\n"
              "equations: {inline: {ode: {theta: omega, omega: -12.5*omega + 230*v}}}\n"),
    "cart_pendulum": (HERE.parent / "problems" / "models" / "cart_pendulum_model.yaml"),
}
SQP = {"qpsol": "qrqp", "max_iter": 50, "print_header": False, "print_iteration": False,
       "print_time": False, "qpsol_options": {"print_iter": False, "print_header": False,
                                              "error_on_fail": False}}


def define(problem: str, workdir: Path) -> MPC:
    model_file = workdir / "model.yaml"
    source = MODELS[problem]
    model_file.write_text(source.read_text() if isinstance(source, Path) else source)
    if problem == "motor":
        mpc = MPC(T=0.1666)
        m = mpc.add_model("plant", str(model_file))
        xc = mpc.parameter("x_current", 2)
        xs, us = mpc.parameter("x_s", 2), mpc.parameter("u_s", 1)
        Q, R, Qf = mpc.parameter("Q", 2), mpc.parameter("R", 1), mpc.parameter("Qf", 2)
        for p, v in ((xc, [0, 0]), (xs, [-3, 0]), (us, 0), (Q, [100, 1]), (R, 0.01),
                     (Qf, [100, 1])):
            mpc.set_value(p, v)
        mpc.add_objective(mpc.integral(cs.sumsqr(cs.sqrt(Q) * (m.x - xs)) + R * (m.v - us) ** 2))
        mpc.add_objective(mpc.at_tf(cs.sumsqr(cs.sqrt(Qf) * (m.x - xs))))
        mpc.subject_to(mpc.at_t0(m.x) == xc)
        mpc.subject_to(-10 <= (m.v <= 10))
        mpc.method(MultipleShooting(N=50, intg="rk"))
    else:
        mpc = MPC(T=2.0)
        m = mpc.add_model("plant", str(model_file))
        xc = mpc.parameter("x_current", 4)
        Q, R = mpc.parameter("Q", 4), mpc.parameter("R", 1)
        for p, v in ((xc, [0, 0.3, 0, 0]), (Q, [10, 10, 0.1, 0.1]), (R, 0.01)):
            mpc.set_value(p, v)
        mpc.add_objective(mpc.integral(cs.sumsqr(cs.sqrt(Q) * m.x) + R * m.F ** 2))
        mpc.add_objective(mpc.at_tf(10 * cs.sumsqr(m.x)))
        mpc.subject_to(mpc.at_t0(m.x) == xc)
        mpc.subject_to(-20 <= (m.F <= 20))
        mpc.subject_to(-1 <= (m.pos <= 1), include_first=False)
        mpc.method(MultipleShooting(N=40, intg="rk", M=2))
    mpc.solver("sqpmethod", SQP)
    return mpc


def main() -> None:
    problem, workdir, steps = sys.argv[1], Path(sys.argv[2]), int(sys.argv[3])
    workdir.mkdir(parents=True, exist_ok=True)
    os.chdir(workdir)  # IMPACT's export writes relative to the working directory
    mpc = define(problem, workdir)
    start = time.perf_counter()
    mpc.export(problem, src_dir=str(workdir))
    build_s = time.perf_counter() - start
    build_dir = workdir / f"{problem}_build_dir"
    code = sum((build_dir / f).stat().st_size for f in (f"{problem}.c", f"{problem}_codegen.c"))
    exe = build_dir / "timing"
    casadi_dir = Path(cs.__file__).parent
    macro = "-DMOTOR" if problem == "motor" else "-DCART_PENDULUM"
    subprocess.run(["cc", "-O2", "-std=c99", macro, f'-DHEADER="{problem}.h"', f"-I{build_dir}",
                    f"-I{HERE}", "-o", str(exe), str(HERE / "impact_timing.c"), f"-L{build_dir}",
                    f"-l{problem}", f"-Wl,-rpath,{build_dir}", f"-L{casadi_dir}",
                    f"-Wl,-rpath,{casadi_dir}", "-lm"], check=True, capture_output=True)
    result = {"problem": problem, "build_s": build_s, "code_bytes": code}
    for mode in ("", "ftz"):
        runs = []
        for _ in range(5):  # the best of a few runs, as for impactc's export
            out = subprocess.run([str(exe), str(build_dir), str(steps), mode], check=True,
                                 capture_output=True, text=True).stdout.split()
            runs.append(dict(zip(out[::2], map(float, out[1::2]), strict=True)))
        values = min(runs, key=lambda r: r["median_us"])
        if mode:
            result["ftz_median_us"] = values["median_us"]
        else:
            result.update(values)
    print(json.dumps(result))


if __name__ == "__main__":
    main()
