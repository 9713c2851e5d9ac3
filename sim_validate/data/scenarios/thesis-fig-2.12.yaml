name: thesis-fig-2.12
extends: thesis-fig-2.8   # every key not given here
description: "Sinusoidal leader input u0 = 0.0625 sin(0.25 t), Figure 2.3 graph; Figs 2.12-2.13"
leader: {input: {kind: sinusoid, amplitude: 0.0625, frequency: 0.25}}
duration: 60
thesis: {figures: "2.12-2.13", section: "2.4.2"}
