# A pendulum on a cart in IMPACT's model format (a model file of its own).
differential_states:
  - {name: pos, unit: m}
  - {name: theta, unit: rad}
  - {name: dpos, unit: m/s}
  - {name: dtheta, unit: rad/s}
controls:
  - {name: F, unit: N}
constants:
  inline:
    mcart: 0.5   # cart mass [kg]
    m: 1         # pendulum mass [kg]
    L: 2         # pendulum length [m]
    g: 9.81      # gravitation [m/s^2]
    mtot: mcart + m
equations:
  inline:
    ode:
      pos: dpos
      theta: dtheta
      dpos: (-m*L*sin(theta)*sq(dtheta) + m*g*cos(theta)*sin(theta) + F) / (mtot - m*sq(cos(theta)))
      dtheta: (-m*L*cos(theta)*sin(theta)*sq(dtheta) + F*cos(theta) + mtot*g*sin(theta)) / (L*(mtot - m*sq(cos(theta))))
