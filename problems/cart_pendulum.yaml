# yaml-language-server: $schema=../schemas/impactc.schema.json
# Stabilize an inverted pendulum on a cart that starts tilted, with its model in its own file.
impactc: 1
name: cart_pendulum
description: Inverted pendulum on a cart, stabilized from a tilt (model in a separate file)

model: {file: models/cart_pendulum_model.yaml}

parameters:
  x_current: {shape: 4, value: [0, 0.3, 0, 0]}
  x_ref:     {shape: 4, value: [0, 0, 0, 0]}
  Q:         {shape: 4, value: [10, 10, 0.1, 0.1]}
  R:         {value: 0.01}

horizon:
  T: 2.0

objective:
  integral: sumsqr(sqrt(Q) * (x - x_ref)) + R*F**2
  terminal: 10*sumsqr(x - x_ref)

constraints:
  - {at: t0, expr: x == x_current}
  - expr: -20 <= F <= 20
  - {expr: -1 <= pos <= 1, include_first: false}

initial_guess:
  theta: {from: 0.3, to: 0}

method:
  type: multiple_shooting
  N: 40
  integrator: rk4
  steps: 2

solver:
  name: sqpmethod
  qpsol: qrqp
  options: {max_iter: 50}
