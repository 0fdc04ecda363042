# yaml-language-server: $schema=../schemas/impactc.schema.json
# MPC of the inverted pendulum on a cart with a terminal constraint: every prediction must end
# at rest, upright, at the reference position (the stabilizing terminal set of MPC theory).
impactc: 1
name: cart_pendulum_mpc
description: Cart pendulum MPC with a terminal equality constraint

model: {file: models/cart_pendulum_model.yaml}

parameters:
  x_current: {shape: 4, value: [0, 0.25, 0, 0]}
  x_ref:     {shape: 4, value: [0, 0, 0, 0]}
  Q:         {shape: 4, value: [10, 10, 0.1, 0.1]}
  R:         {value: 0.05}

horizon:
  T: 2.0

objective:
  integral: sumsqr(sqrt(Q) * (x - x_ref)) + R*F**2

constraints:
  - {at: t0, expr: x == x_current}
  - {at: tf, expr: x == x_ref}
  - expr: -20 <= F <= 20
  - {expr: -1 <= pos <= 1, include_first: false}

method:
  type: multiple_shooting
  N: 40
  integrator: rk4
  steps: 2

solver:
  name: impactc_sqp
