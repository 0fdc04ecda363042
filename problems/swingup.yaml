# yaml-language-server: $schema=../schemas/impactc.schema.json
# Swing the pendulum of the cart up from hanging down to upright and hold the cart there,
# integrated by an implicit collocation step (Radau, solved by Newton inside each interval).
impactc: 1
name: swingup
description: Pendulum swing-up on a cart with an implicit integrator

model: {file: models/cart_pendulum_model.yaml}

parameters:
  x_current: {shape: 4, value: [0, 3.14159265, 0, 0]}
  x_goal:    {shape: 4, value: [0, 0, 0, 0]}

horizon:
  T: 4.0

initial_guess:
  theta: {from: 3.14159265, to: 0}

objective:
  integral: 1e-2*F**2 + sumsqr(x - x_goal)

constraints:
  - {at: t0, expr: x == x_current}
  - {at: tf, expr: x == x_goal}
  - expr: -25 <= F <= 25
  - {expr: -1.5 <= pos <= 1.5, include_first: false}

method:
  type: multiple_shooting
  N: 40
  integrator: collocation
  degree: 2

solver:
  name: impactc_sqp
