name: thesis-fig-2.12
description: "Sinusoidal leader input u0 = 0.0625 sin(0.25 t), Figure 2.3 graph; Figs 2.12-2.13"
graph: thesis-fig-2.3
gains: {theta: 13, lambda: 1.2, cbar: 1}
sampling: {tau_m: 0.01, tau_M: 0.1, seed: 1}
leader: {r0: [0], v0: [0], input: {kind: sinusoid, amplitude: 0.0625, frequency: 0.25}}
initial: {seed: 3}
duration: 60
output_dt: 0.01
thesis: {figures: "2.12-2.13", section: "2.4.2"}
