name: thesis-fig-3.10
extends: thesis-fig-3.4   # every key not given here
description: "Time-varying circular formation (radius 10 m, 0.1 rad/s), leader stationary; Figs 3.10-3.11"
formation: {kind: circular, radius: 10, rate: 0.1}
duration: 80
thesis: {figures: "3.10-3.11", section: "3.2.3.2", note: "phases 2 pi (i - 1)/6 as in the thesis"}
