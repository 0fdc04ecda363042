# A stirred-tank reactor whose temperature is ~1e2 K and heat ~1e4 W: badly scaled for a solver
# that sees physical units; its scales give it variables of order 1.
impactc: 1
name: reactor
description: A badly scaled stirred-tank reactor (states ~1 and ~1e2, heat ~1e4)
model:
  differential_states:
    - {name: c, unit: mol/L}
    - {name: temp, unit: K, scale: 100}
  controls:
    - {name: Q, unit: W, scale: 10000}
  constants:
    inline: {k0: 7.2e10, E: 8750, tau: 100, cin: 1, Tin: 350, dH: 5, rho_cp: 4000}
  equations:
    inline:
      ode:
        c: -k0*exp(-E/temp)*c + (cin - c)/tau
        temp: (Tin - temp)/tau + dH*k0*exp(-E/temp)*c + Q/rho_cp
parameters:
  x_0: {shape: 2, value: [0.9, 310]}
horizon: {T: 100}
initial_guess:
  c: 0.9
  temp: 310
objective:
  integral: 10*(c - 0.5)**2 + 1e-2*(temp - 340)**2 + 1e-9*Q**2
constraints:
  - {at: t0, expr: x == x_0}
  - expr: -30000 <= Q <= 30000
  - expr: temp <= 400
method: {type: multiple_shooting, N: 40, steps: 2}
solver: {name: ipopt}
