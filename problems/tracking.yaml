# yaml-language-server: $schema=../schemas/impactc.schema.json
# The DC motor follows a reference trajectory given per grid point (grid: control+).
# Linear dynamics, quadratic objective, linear constraints: a QP, solved here by clarabel.
impactc: 1
name: tracking
description: DC motor following a reference angle trajectory (a QP)

model:
  differential_states:
    - {name: theta, unit: rad}
    - {name: omega, unit: rad/s}
  controls:
    - {name: v, unit: V}
  constants:
    inline:
      a: 12.5
      b: 230
  equations:
    inline:
      ode:
        theta: omega
        omega: -a*omega + b*v

parameters:
  x_meas: {shape: 2, value: [0, 0]}
  theta_ref:
    grid: control+
    value: [0, 0, 0, 0, 0, -0.5, -1, -1.5, -2, -2.5, -3, -3, -3, -3, -3, -3, -3, -3, -3, -3, -3]
  w: {value: 100}
  r: {value: 0.01}

horizon:
  T: 0.2

objective:
  sum: w*(theta - theta_ref)**2 + r*v**2
  terminal: w*(theta - theta_ref)**2

constraints:
  - {at: t0, expr: x == x_meas}
  - expr: -10 <= v <= 10
  - {expr: -50 <= omega <= 50, include_first: false}

method:
  type: multiple_shooting
  N: 20
  integrator: rk4

solver:
  name: clarabel
