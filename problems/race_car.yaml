# yaml-language-server: $schema=../schemas/impactc.schema.json
# A race car on a winding track, in path coordinates (a kinematic bicycle; after acados' race
# car example): as far along the track as it gets in 3 s, within the track's width, with a
# speed limit that depends on where on the track the car is (slow through the tight bend).
impactc: 1
name: race_car
description: Race car on a winding track with a path-dependent speed limit (N = 100)

model:
  differential_states:
    - {name: s, unit: m, description: progress along the center line}
    - {name: n, unit: m, description: lateral offset}
    - {name: alpha, unit: rad, description: heading relative to the center line}
    - {name: speed, unit: m/s}
  controls:
    - {name: accel, unit: m/s^2}
    - {name: steer, unit: rad}
  constants:
    inline:
      wheelbase: 0.5
  equations:
    inline:
      outputs:
        kappa: 0.6*sin(0.8*s)          # the track's curvature
        sdot: speed*cos(alpha)/(1 - n*kappa)
      ode:
        s: sdot
        n: speed*sin(alpha)
        alpha: speed*tan(steer)/wheelbase - kappa*sdot
        speed: accel

parameters:
  x_current: {shape: 4, value: [0, 0, 0, 1]}
  half_width: {value: 0.35}

horizon:
  T: 3.0

initial_guess:
  s: {from: 0, to: 6}
  speed: 2

objective:
  terminal: -s
  integral: 0.05*accel**2 + 0.5*steer**2

constraints:
  - {at: t0, expr: x == x_current}
  - {expr: -half_width <= n <= half_width, include_first: false}
  - expr: -4 <= accel <= 4
  - expr: -0.6 <= steer <= 0.6
  - {expr: "0 <= speed <= 3 - 1.5*exp(-(s - 4)**2)", include_first: false}

method:
  type: multiple_shooting
  N: 100
  integrator: rk4

solver:
  name: impactc_sqp
