# yaml-language-server: $schema=../../../schemas/impactc.schema.json
# A unicycle (as Rockit's motion-planning examples) asked to reach a goal it cannot reach in
# the time it has (6.4 m away at 1 m/s for 3 s): the terminal goal is soft, so the optimum
# stops as close as its speed allows, facing the goal.
impactc: 1
name: unicycle
description: a unicycle and a soft terminal goal out of its reach

model:
  differential_states:
    - {name: px, unit: m}
    - {name: py, unit: m}
    - {name: theta, unit: rad}
  controls:
    - {name: v, unit: m/s}
    - {name: omega, unit: rad/s}
  equations:
    inline:
      ode:
        px: v*cos(theta)
        py: v*sin(theta)
        theta: omega

parameters:
  goal: {shape: 2, value: [5, 4]}

horizon: {T: 3}

objective:
  sum: dt*(0.1*v**2 + 0.1*omega**2)

constraints:
  - {at: t0, expr: x == 0}
  - {at: tf, expr: "vertcat(px, py) == goal", soft: {linear: 10, quadratic: 1}}
  - expr: -1 <= v <= 1
  - expr: -2 <= omega <= 2

method: {type: multiple_shooting, N: 30, integrator: rk4}

solver: {name: impactc_sqp}
