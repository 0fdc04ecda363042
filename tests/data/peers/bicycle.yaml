# yaml-language-server: $schema=../../../schemas/impactc.schema.json
# A kinematic bicycle (as Rockit's and acados' car examples) driven in minimum time to a pose
# beside its start, a lane change with a steering angle and an acceleration bounded, at rest at
# both ends.
impactc: 1
name: bicycle
description: minimum-time lane change of a kinematic bicycle

model:
  differential_states:
    - {name: px, unit: m}
    - {name: py, unit: m}
    - {name: psi, unit: rad}
    - {name: v, unit: m/s}
  controls:
    - {name: a, unit: m/s^2}
    - {name: delta, unit: rad}
  constants: {inline: {L: 2.5}}
  equations:
    inline:
      ode:
        px: v*cos(psi)
        py: v*sin(psi)
        psi: v*tan(delta)/L
        v: a

parameters:
  x0: {shape: 4, value: [0, 0, 0, 0]}
  xf: {shape: 4, value: [30, 4, 0, 0]}

horizon:
  T: {free: true, guess: 8, min: 1, max: 30}

initial_guess:
  px: {from: 0, to: 30}
  v: 3

objective:
  terminal: T
  sum: dt*(1e-3*a**2 + 1e-2*delta**2)

constraints:
  - {at: t0, expr: x == x0}
  - {at: tf, expr: x == xf}
  - expr: -3 <= a <= 2
  - expr: -0.5 <= delta <= 0.5
  - expr: 0 <= v <= 15

method: {type: multiple_shooting, N: 40, integrator: rk4, steps: 2}

solver: {name: impactc_sqp}
