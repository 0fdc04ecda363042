# yaml-language-server: $schema=../../../schemas/impactc.schema.json
# A rocket's vertical ascent in SI units and without any scale: an altitude of 1e4 m, a mass of
# 1e4 kg, a thrust of 1e5 N (as CasADi's rocket examples, here with an atmosphere's drag): it
# must reach 10 km at rest in 100 s with as little fuel as it can, its thrust smoothed by a
# small quadratic cost.
impactc: 1
name: rocket
description: a badly scaled rocket ascent, in SI units

model:
  differential_states:
    - {name: h, unit: m}
    - {name: v, unit: m/s}
    - {name: m, unit: kg}
  controls:
    - {name: F, unit: N}
  constants:
    inline: {g: 9.81, c: 3000, rho0: 1.225, H: 8500, CdA: 0.5}
  equations:
    inline:
      ode:
        h: v
        v: (F - 0.5*rho0*exp(-h/H)*CdA*v*fabs(v))/m - g
        m: -F/c

parameters:
  x0: {shape: 3, value: [0, 0, 10000]}

horizon: {T: 100}

initial_guess:
  h: {from: 0, to: 10000}
  m: 10000
  F: 100000

objective:
  terminal: -m
  sum: dt*1e-9*F**2

constraints:
  - {at: t0, expr: x == x0}
  - {at: tf, expr: h == 10000}
  - {at: tf, expr: v == 0}
  - expr: 0 <= F <= 200000
  - expr: m >= 3000
  - expr: h >= 0

method: {type: multiple_shooting, N: 60, integrator: rk4, steps: 2}

solver: {name: impactc_sqp}
