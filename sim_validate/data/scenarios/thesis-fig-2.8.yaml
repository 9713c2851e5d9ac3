name: thesis-fig-2.8
description: "Stationary leader (step), Figure 2.3 graph; Figs 2.4-2.9 (estimation, sampling, consensus, errors)"
graph: thesis-fig-2.3
gains: {theta: 13, lambda: 1.2, cbar: 1}
sampling: {tau_m: 0.01, tau_M: 0.1, seed: 1}
leader: {r0: [0], v0: [0], input: {kind: zero}}
initial: {seed: 3}
duration: 30
output_dt: 0.01
thesis: {figures: "2.4-2.9", section: "2.4.2", note: "initial conditions are random in the thesis; seeded here"}
