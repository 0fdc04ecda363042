# yaml-language-server: $schema=../schemas/impactc.schema.json
# A chain of four masses joined by springs (acados' chain_mass example): the first is fixed at
# the origin, the last is moved by its velocity (the controls), the two in between swing
# under gravity. Bring the chain back to rest from a disturbed state, the free masses kept off
# a wall at y = -0.05.
impactc: 1
name: chain
description: Chain of 4 masses (nx 15, nu 3) brought to rest, after acados' chain_mass

model:
  differential_states:
    - {name: x1, unit: m}
    - {name: y1, unit: m}
    - {name: z1, unit: m}
    - {name: x2, unit: m}
    - {name: y2, unit: m}
    - {name: z2, unit: m}
    - {name: x3, unit: m, description: the controlled end}
    - {name: y3, unit: m}
    - {name: z3, unit: m}
    - {name: vx1, unit: m/s}
    - {name: vy1, unit: m/s}
    - {name: vz1, unit: m/s}
    - {name: vx2, unit: m/s}
    - {name: vy2, unit: m/s}
    - {name: vz2, unit: m/s}
  controls:
    - {name: ux, unit: m/s}
    - {name: uy, unit: m/s}
    - {name: uz, unit: m/s}
  constants:
    inline:
      stiffness: 1.0      # D [N/m]
      rest_length: 0.033  # L [m]
      mass: 0.033         # [kg]
      gravity: 9.81
  equations:
    inline:
      outputs:
        d1: vertcat(x1, y1, z1)             # from the fixed mass at the origin
        d2: vertcat(x2 - x1, y2 - y1, z2 - z1)
        d3: vertcat(x3 - x2, y3 - y2, z3 - z2)
        f1: stiffness*(1 - rest_length/norm_2(d1))*d1
        f2: stiffness*(1 - rest_length/norm_2(d2))*d2
        f3: stiffness*(1 - rest_length/norm_2(d3))*d3
        a1: (f2 - f1)/mass - vertcat(0, 0, gravity)
        a2: (f3 - f2)/mass - vertcat(0, 0, gravity)
      ode:
        x1: vx1
        y1: vy1
        z1: vz1
        x2: vx2
        y2: vy2
        z2: vz2
        x3: ux
        y3: uy
        z3: uz
        vx1: a1[0]
        vy1: a1[1]
        vz1: a1[2]
        vx2: a2[0]
        vy2: a2[1]
        vz2: a2[2]

parameters:
  x_current:
    shape: 15
    value: [0.25, 0.15, -0.30, 0.60, 0.25, -0.25, 0.9, 0.3, 0.1, 0, 0, 0, 0, 0, 0]
  x_rest:
    shape: 15
    value: [0.329904996432, 0, -0.347668029603, 0.670095003568, 0, -0.347668029603,
            1, 0, 0, 0, 0, 0, 0, 0, 0]

horizon:
  T: 8.0

initial_guess:   # the rest position (a chain folded onto the origin has no spring direction)
  x1: 0.33
  z1: -0.35
  x2: 0.67
  z2: -0.35
  x3: 1

objective:
  integral: 25*sumsqr(x[0:9] - x_rest[0:9]) + sumsqr(x[9:15]) + 0.1*sumsqr(u)

constraints:
  - {at: t0, expr: x == x_current}
  - expr: -1 <= u <= 1
  - {expr: "y1 >= -0.05", include_first: false}
  - {expr: "y2 >= -0.05", include_first: false}

method:
  type: multiple_shooting
  N: 40
  integrator: rk4
  steps: 2

solver:
  name: impactc_sqp
