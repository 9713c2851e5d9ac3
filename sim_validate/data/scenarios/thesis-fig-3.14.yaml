name: thesis-fig-3.14
description: "Time-varying circular formation (radius 10 m, 0.1 rad/s), leader constant input (0.03, 0.02) m/s^2; Figs 3.14-3.15"
graph: thesis-fig-3.2
gains: {theta: 11, lambda: 1, cbar: 1}
sampling: {tau_m: 0.01, tau_M: 0.13, seed: 1}
leader: {r0: [0, 0], v0: [0, 0], input: {kind: constant, value: [0.03, 0.02]}}
initial: {seed: 4}
formation: {kind: circular, radius: 10, rate: 0.1}
duration: 80
output_dt: 0.01
thesis: {figures: "3.14-3.15", section: "3.2.3.2", note: "phases 2 pi (i - 1)/6 as in the thesis"}
