# yaml-language-server: $schema=../schemas/impactc.schema.json
# MPC of the inverted pendulum on a cart with a terminal constraint: every prediction must end
# at rest, upright, at the reference position (the stabilizing terminal set of MPC theory).
impactc: 1
name: cart_pendulum_mpc
description: Cart pendulum MPC with a terminal equality constraint

model: {file: models/cart_pendulum_model.yaml}

parameters:
  x_current: {shape: 4, value: [0, 0.25, 0, 0]}
  x_ref:     {shape: 4, value: [0.3, 0, 0, 0]}
  Q:         {shape: 4, value: [10, 10, 0.1, 0.1]}
  R:         {value: 0.05}

horizon:
  T: 1.5

objective:
  integral: sumsqr(sqrt(Q) * (x - x_ref)) + R*F**2

constraints:
  - {at: t0, expr: x == x_current}
  - {at: tf, expr: x == x_ref}
  - expr: -15 <= F <= 15
  - {expr: -0.8 <= pos <= 0.8, include_first: false}

method:
  type: multiple_shooting
  N: 30
  integrator: rk4
  steps: 2

solver:
  name: impactc_sqp
