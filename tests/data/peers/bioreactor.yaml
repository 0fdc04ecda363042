# yaml-language-server: $schema=../../../schemas/impactc.schema.json
# do-mpc's fed-batch bioreactor: the feed of substrate that maximizes the product, its biomass
# and product bounded, by direct collocation of a high degree (Radau, degree 4, eight
# elements per interval, as Rockit's collocation examples use many).
impactc: 1
name: bioreactor
description: do-mpc's batch bioreactor by high-degree collocation

model:
  differential_states:
    - {name: X_s, unit: mol/l}
    - {name: S_s, unit: mol/l}
    - {name: P_s, unit: mol/l}
    - {name: V_s, unit: m3}
  controls:
    - {name: inp, unit: m3/h}
  constants:
    inline: {mu_m: 0.02, K_m: 0.05, K_i: 5.0, v_par: 0.004, Y_p: 1.2, Y_x: 0.5, S_in: 200.0}
  equations:
    inline:
      ode:
        X_s: mu_m*S_s/(K_m + S_s + S_s**2/K_i)*X_s - inp/V_s*X_s
        S_s: -mu_m*S_s/(K_m + S_s + S_s**2/K_i)*X_s/Y_x - v_par*X_s/Y_p + inp/V_s*(S_in - S_s)
        P_s: v_par*X_s - inp/V_s*P_s
        V_s: inp

parameters:
  x0: {shape: 4, value: [1.0, 0.5, 0.0, 120.0]}

horizon: {T: 20}

initial_guess:
  X_s: 1.0
  S_s: 0.5
  V_s: 120
  inp: 0.05

objective:
  sum: -P_s + 1e-4*(inp - previous(inp))**2
  terminal: -P_s

constraints:
  - {at: t0, expr: x == x0}
  - expr: 0 <= X_s <= 3.7
  - expr: S_s >= -0.01
  - expr: 0 <= P_s <= 3.0
  - expr: V_s >= 0
  - expr: 0 <= inp <= 0.2

method: {type: direct_collocation, N: 20, degree: 4, scheme: radau, steps: 8}

solver: {name: impactc_sqp}
