name: thesis-fig-2.10
description: "Leader at constant velocity 5 m/s (ramp), Figure 2.3 graph; Figs 2.10-2.11"
graph: thesis-fig-2.3
gains: {theta: 13, lambda: 1.2, cbar: 1}
sampling: {tau_m: 0.01, tau_M: 0.1, seed: 1}
leader: {r0: [0], v0: [5], input: {kind: zero}}
initial: {seed: 3}
duration: 30
output_dt: 0.01
thesis: {figures: "2.10-2.11", section: "2.4.2"}
