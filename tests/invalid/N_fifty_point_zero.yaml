# expect: 31:6: must be an integer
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
        theta: omega
        omega: -a*omega + b*v
parameters:
  x_meas: {shape: 2, value: [0, 0]}
  Q: {shape: [2, 2], value: [[1, 0], [0, 1]]}
horizon:
  T: 0.5
objective:
  integral: x.T @ Q @ x + v**2
constraints:
  - {at: t0, expr: x == x_meas}
  - expr: -10 <= v <= 10
method:
  type: multiple_shooting
  N: 50.0
solver:
  name: sqpmethod
