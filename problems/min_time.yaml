# yaml-language-server: $schema=../schemas/impactc.schema.json
# Minimum time for a double integrator from rest at 0 to rest at 1 with |a| <= 1.
# The optimum is bang-bang with one switch at half time: T = 2.
impactc: 1
name: min_time
description: Minimum-time double integrator (free end time; the optimum is T = 2)

model:
  differential_states:
    - {name: p, unit: m}
    - {name: v, unit: m/s}
  controls:
    - {name: a, unit: m/s^2}
  equations:
    inline:
      ode:
        p: v
        v: a

horizon:
  T: {free: true, guess: 1.5, min: 0.1, max: 10}

initial_guess:
  p: {from: 0, to: 1}
  v: 0.5

objective:
  terminal: T

constraints:
  - {at: t0, expr: x == 0}
  - {at: tf, expr: "p == 1"}
  - {at: tf, expr: "v == 0"}
  - expr: -1 <= a <= 1

method:
  type: multiple_shooting
  N: 20
  integrator: rk4

solver:
  name: ipopt
