# yaml-language-server: $schema=../../../schemas/impactc.schema.json
# do-mpc's CSTR example (examples/CSTR) with its robust multi-stage MPC, n_robust = 1: the
# reaction rates' uncertain factors alpha (in E_A_ad) and beta (in K0_ab) take 3 values each,
# so the tree branches into 9 scenarios at the first stage. As do-mpc's template: Radau
# collocation of degree 2, one element per interval; the state bounds at every collocation
# point but those inside the last interval (intervals: all_but_last) and at x_N; the input
# moves penalized in the solver's scaled units (do-mpc's set_rterm on its scaled inputs);
# T_R <= 140 soft at the grid points 0..N-1. do-mpc does not average a slack's penalty over
# the scenarios as it does the rest of the objective: 100 per scenario is 900 in the mean.
impactc: 1
name: cstr_robust
description: do-mpc's CSTR, robust multi-stage MPC over 9 scenarios of alpha and beta

model:
  differential_states:
    - {name: C_a, unit: mol/l}
    - {name: C_b, unit: mol/l}
    - {name: T_R, unit: degC, scale: 100}
    - {name: T_K, unit: degC, scale: 100}
  controls:
    - {name: F, unit: 1/h, scale: 100}
    - {name: Q_dot, unit: kW, scale: 2000}
  constants:
    inline:
      K0_ab: 1.287e12
      K0_bc: 1.287e12
      K0_ad: 9.043e9
      E_A_ab: 9758.3
      E_A_bc: 9758.3
      E_A_ad: 8560.0
      H_R_ab: 4.2
      H_R_bc: -11.0
      H_R_ad: -41.85
      Rou: 0.9342
      Cp: 3.01
      Cp_k: 2.0
      A_R: 0.215
      V_R: 10.01
      m_k: 5.0
      T_in: 130.0
      K_w: 4032.0
      C_A0: 5.1
  equations:
    inline:
      ode:
        C_a: F*(C_A0 - C_a) - beta*K0_ab*exp(-E_A_ab/(T_R + 273.15))*C_a - K0_ad*exp(-alpha*E_A_ad/(T_R + 273.15))*C_a**2
        C_b: -F*C_b + beta*K0_ab*exp(-E_A_ab/(T_R + 273.15))*C_a - K0_bc*exp(-E_A_bc/(T_R + 273.15))*C_b
        T_R: (beta*K0_ab*exp(-E_A_ab/(T_R + 273.15))*C_a*H_R_ab + K0_bc*exp(-E_A_bc/(T_R + 273.15))*C_b*H_R_bc + K0_ad*exp(-alpha*E_A_ad/(T_R + 273.15))*C_a**2*H_R_ad)/(-Rou*Cp) + F*(T_in - T_R) + K_w*A_R*(T_K - T_R)/(Rou*Cp*V_R)
        T_K: (Q_dot + K_w*A_R*(T_R - T_K))/(m_k*Cp_k)

parameters:
  x0: {shape: 4, value: [0.8, 0.5, 134.14, 130.0]}
  alpha: {value: [1.0]}
  beta: {value: [1.0]}

uncertainty:
  parameters: {alpha: [1.0, 1.05, 0.95], beta: [1.0, 1.1, 0.9]}
  robust_horizon: 1

horizon: {T: 0.1}

initial_guess:
  C_a: 0.8
  C_b: 0.5
  T_R: 134.14
  T_K: 130.0
  F: 0
  Q_dot: 0

objective:
  sum: (C_b - 0.6)**2 + 0.1*((F - previous(F))/100)**2 + 1e-3*((Q_dot - previous(Q_dot))/2000)**2
  terminal: (C_b - 0.6)**2

constraints:
  - {at: t0, expr: x == x0}
  - {expr: 0.1 <= C_a <= 2, grid: integrator, intervals: all_but_last}
  - {expr: 0.1 <= C_b <= 2, grid: integrator, intervals: all_but_last}
  - {expr: T_R >= 50, grid: integrator, intervals: all_but_last}
  - {expr: 50 <= T_K <= 140, grid: integrator, intervals: all_but_last}
  - {expr: T_R <= 140, soft: {linear: 900}, include_last: false}
  - expr: 5 <= F <= 100
  - expr: -8500 <= Q_dot <= 0

method: {type: direct_collocation, N: 20, degree: 2, scheme: radau, steps: 1}

solver: {name: ipopt}
