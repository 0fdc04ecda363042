# yaml-language-server: $schema=../schemas/impactc.schema.json
# A unicycle drives from (0, 0) to (1, 1) in the least time, around a round obstacle that the
# straight line of the initial guess runs through (free end time; after Rockit's examples).
impactc: 1
name: obstacle
description: Minimum-time unicycle around a circular obstacle (free end time)

model:
  differential_states:
    - {name: px, unit: m}
    - {name: py, unit: m}
    - {name: heading, unit: rad}
  controls:
    - {name: v, unit: m/s}
    - {name: w, unit: rad/s}
  equations:
    inline:
      ode:
        px: v*cos(heading)
        py: v*sin(heading)
        heading: w

parameters:
  start:    {shape: 3, value: [0, 0, 0.7854]}
  goal:     {shape: 2, value: [1, 1]}
  center:   {shape: 2, value: [0.45, 0.55]}
  radius:   {value: 0.2}

horizon:
  T: {free: true, guess: 2, min: 0.5, max: 10}

initial_guess:
  px: {from: 0, to: 1}
  py: {from: 0, to: 1}
  heading: 0.7854
  v: 0.8

objective:
  terminal: T
  sum: 1e-3*(v**2 + w**2)

constraints:
  - {at: t0, expr: x == start}
  - {at: tf, expr: "px == goal[0]"}
  - {at: tf, expr: "py == goal[1]"}
  - expr: 0 <= v <= 1
  - expr: -3 <= w <= 3
  - {expr: "(px - center[0])**2 + (py - center[1])**2 >= radius**2", include_first: false}

method:
  type: multiple_shooting
  N: 40
  integrator: rk4

solver:
  name: impactc_sqp

