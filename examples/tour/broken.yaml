# The README's example of a broken file: `impactc check examples/tour/broken.yaml` reports all
# three of its errors at once, each where it is.
impactc: 1
name: motor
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
        theta: omegaa
        omega: -a*omega + b*v
parameters:
  x_meas: {shape: 2, value: [0, 0]}
  x_s: {shape: 3, value: [-3, 0, 0]}
horizon:
  T: 0.1666
objective:
  integral: sumsqr(x - x_s[0:2]) + 0.01*v**2
constraints:
  - {at: t0, expr: x == x_meas}
  - {at: tf, expr: x == x_s}
  - expr: -10 <= v <= 10
method:
  type: multiple_shooting
  N: 50
solver:
  name: sqpmethd
