# yaml-language-server: $schema=../schemas/impactc.schema.json
# Two masses coupled by springs, the force on the second, as a discrete-time model: the next
# state after one interval dt (semi-implicit Euler), driven from rest at 1 m back to 0; the
# force's rate is penalized and bounded with previous(F), its value on the previous interval
# (at k = 0 the parameter u_prev: the force applied last).
impactc: 1
name: mass_spring
description: Discrete-time chain of two masses and springs

model:
  differential_states:
    - {name: p1, unit: m}
    - {name: v1, unit: m/s}
    - {name: p2, unit: m}
    - {name: v2, unit: m/s}
  controls:
    - {name: F, unit: N}
  constants:
    inline:
      k: 4.0
      m: 0.5
  equations:
    inline:
      discrete:
        v1: v1 + dt*(-2*k*p1 + k*p2)/m
        p1: p1 + dt*(v1 + dt*(-2*k*p1 + k*p2)/m)
        v2: v2 + dt*(k*p1 - k*p2 + F)/m
        p2: p2 + dt*(v2 + dt*(k*p1 - k*p2 + F)/m)

parameters:
  x_0: {shape: 4, value: [1, 0, 1, 0]}

horizon:
  T: 4.0

objective:
  sum: dt*(sumsqr(x) + 0.1*F**2) + 0.5*(F - previous(F))**2
  terminal: 10*sumsqr(x)

constraints:
  - {at: t0, expr: x == x_0}
  - expr: -2 <= F <= 2
  - expr: -0.2 <= F - previous(F) <= 0.2

method:
  type: multiple_shooting
  N: 40
