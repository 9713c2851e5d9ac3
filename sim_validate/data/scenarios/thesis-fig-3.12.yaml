name: thesis-fig-3.12
extends: thesis-fig-3.10   # every key not given here
description: "Time-varying circular formation (radius 10 m, 0.1 rad/s), leader constant velocity (1, 1) m/s; Figs 3.12-3.13"
leader: {v0: [1, 1]}
thesis: {figures: "3.12-3.13", section: "3.2.3.2", note: "phases 2 pi (i - 1)/6 as in the thesis"}
