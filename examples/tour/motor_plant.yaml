# A plant for `impactc simulate problems/motor.yaml --plant examples/tour/motor_plant.yaml`:
# the motor of problems/motor.yaml with 20 % less gain and more damping (a model-plant mismatch).
differential_states:
  - {name: theta, unit: rad}
  - {name: omega, unit: rad/s}
controls:
  - {name: v, unit: V}
constants:
  inline:
    a: 14.0
    b: 184
equations:
  inline:
    ode:
      theta: omega
      omega: -a*omega + b*v
