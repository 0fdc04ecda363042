# yaml-language-server: $schema=../../../schemas/impactc.schema.json
# A Furuta pendulum (a rotary arm and a pendulum on its end, Cazzolato and Prime's simplified
# model, as IMPACT's tutorial) swung up from hanging down, from a guess of zero everywhere:
# the arm's torque is too small to lift it in one go, and a swing-up from nothing takes
# more iterations than a closed loop's default (ipopt takes 228).
impactc: 1
name: furuta
description: Furuta pendulum swing-up from hanging, from a zero guess

model:
  differential_states:
    - {name: theta1, unit: rad}
    - {name: theta2, unit: rad}
    - {name: dtheta1, unit: rad/s}
    - {name: dtheta2, unit: rad/s}
  controls:
    - {name: tau, unit: N*m}
  constants:
    inline:
      g: 9.81
      m2: 0.024
      L1: 0.085
      l2: 0.0645
      J0h: 4.0e-4
      J2h: 1.33e-4
      b1: 5.0e-4
      b2: 1.0e-5
  equations:
    inline:
      ode:
        theta1: dtheta1
        theta2: dtheta2
        dtheta1: "(J2h*(tau - b1*dtheta1 + m2*L1*l2*sin(theta2)*dtheta2**2 - J2h*sin(2*theta2)*dtheta1*dtheta2) - m2*L1*l2*cos(theta2)*(-b2*dtheta2 + 0.5*J2h*sin(2*theta2)*dtheta1**2 - m2*g*l2*sin(theta2)))/((J0h + J2h*sin(theta2)**2)*J2h - (m2*L1*l2*cos(theta2))**2)"
        dtheta2: "((J0h + J2h*sin(theta2)**2)*(-b2*dtheta2 + 0.5*J2h*sin(2*theta2)*dtheta1**2 - m2*g*l2*sin(theta2)) - m2*L1*l2*cos(theta2)*(tau - b1*dtheta1 + m2*L1*l2*sin(theta2)*dtheta2**2 - J2h*sin(2*theta2)*dtheta1*dtheta2))/((J0h + J2h*sin(theta2)**2)*J2h - (m2*L1*l2*cos(theta2))**2)"

parameters:
  x0: {shape: 4, value: [0, 0, 0, 0]}

horizon: {T: 2.5}

objective:
  sum: dt*(1e-2*theta1**2 + 1e-4*dtheta1**2 + 1e2*tau**2)
  terminal: 10*(theta2 - pi)**2 + 1e-2*dtheta2**2 + 1e-2*dtheta1**2

constraints:
  - {at: t0, expr: x == x0}
  - {at: tf, expr: "vertcat(theta2, dtheta2) == vertcat(pi, 0)"}
  - expr: -0.04 <= tau <= 0.04

method: {type: multiple_shooting, N: 50, integrator: rk4, steps: 2}

solver: {name: impactc_sqp, options: {max_iter: 200}}
