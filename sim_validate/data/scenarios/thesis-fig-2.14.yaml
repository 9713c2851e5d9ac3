name: thesis-fig-2.14
description: "Sinusoidal leader input with the second gain set theta = 8, lambda = 0.8; Figs 2.14-2.15"
graph: thesis-fig-2.3
gains: {theta: 8, lambda: 0.8, cbar: 1}
sampling: {tau_m: 0.01, tau_M: 0.1, seed: 1}
leader: {r0: [0], v0: [0], input: {kind: sinusoid, amplitude: 0.0625, frequency: 0.25}}
initial: {seed: 3}
duration: 60
output_dt: 0.01
thesis: {figures: "2.14-2.15", section: "2.4.2", note: "larger final error than thesis-fig-2.12, as (2.23) predicts qualitatively"}
