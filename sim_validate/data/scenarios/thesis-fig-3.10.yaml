name: thesis-fig-3.10
description: "Time-varying circular formation (radius 10 m, 0.1 rad/s), leader stationary; Figs 3.10-3.11"
graph: thesis-fig-3.2
gains: {theta: 11, lambda: 1, cbar: 1}
sampling: {tau_m: 0.01, tau_M: 0.13, seed: 1}
leader: {r0: [0, 0], v0: [0, 0], input: {kind: zero}}
initial: {seed: 4}
formation: {kind: circular, radius: 10, rate: 0.1}
duration: 80
output_dt: 0.01
thesis: {figures: "3.10-3.11", section: "3.2.3.2", note: "phases 2 pi (i - 1)/6 as in the thesis"}
