# expect: 4:15: is not a .yaml file
impactc: 1
name: motor
model: {file: /etc/passwd}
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
  N: 10
solver:
  name: sqpmethod
