# A schedule for `impactc simulate problems/motor.yaml --schedule examples/tour/motor_steps.yaml`:
# the motor's reference angle x_s steps to -3 rad at t = 0.1 s and back to -1 rad at t = 0.3 s.
schedule:
  - {t: 0.1, set: {x_s: [-3, 0]}}
  - {t: 0.3, set: {x_s: [-1, 0]}}
