name: thesis-fig-3.14
extends: thesis-fig-3.10   # every key not given here
description: "Time-varying circular formation (radius 10 m, 0.1 rad/s), leader constant input (0.03, 0.02) m/s^2; Figs 3.14-3.15"
leader: {input: {kind: constant, value: [0.03, 0.02]}}
thesis: {figures: "3.14-3.15", section: "3.2.3.2", note: "phases 2 pi (i - 1)/6 as in the thesis"}
