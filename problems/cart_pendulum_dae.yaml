# yaml-language-server: $schema=../schemas/impactc.schema.json
# A bob on a rod hanging from a cart, in Cartesian coordinates: the rod force lam is an
# algebraic state (index-1 form of the rod constraint). The cart moves by 0.5 m and stops
# with the bob at rest below it.
impactc: 1
name: cart_pendulum_dae
description: Hanging pendulum on a cart as a DAE, moved by 0.5 m

model:
  differential_states:
    - {name: xc, unit: m, description: cart position}
    - {name: px, unit: m, description: bob x}
    - {name: py, unit: m, description: bob y}
    - {name: vc, unit: m/s}
    - {name: vx, unit: m/s}
    - {name: vy, unit: m/s}
  algebraic_states:
    - {name: lam, unit: N/m, description: rod force per unit length}
  controls:
    - {name: F, unit: N}
  constants:
    inline:
      M: 1.0      # cart mass [kg]
      m: 0.5      # bob mass [kg]
      g: 9.81     # [m/s^2]
  equations:
    inline:
      outputs:
        rx: px - xc
        ax: -lam*rx/m
        ay: -lam*py/m - g
        ac: (F + lam*rx)/M
      ode:
        xc: vc
        px: vx
        py: vy
        vc: ac
        vx: ax
        vy: ay
      alg:
        - rx*(ax - ac) + py*ay + (vx - vc)**2 + vy**2

parameters:
  x_current: {shape: 6, value: [0, 0, -1, 0, 0, 0]}
  x_goal:    {shape: 6, value: [0.5, 0.5, -1, 0, 0, 0]}

horizon:
  T: 2.0

initial_guess:
  py: -1
  lam: 4.905
  xc: {from: 0, to: 0.5}
  px: {from: 0, to: 0.5}

objective:
  integral: F**2 + 10*sumsqr(x - x_goal)
  terminal: 100*sumsqr(x - x_goal)

constraints:
  - {at: t0, expr: x == x_current}
  - expr: -5 <= F <= 5

method:
  type: multiple_shooting
  N: 20
  integrator: collocation
  degree: 3

solver:
  name: ipopt
