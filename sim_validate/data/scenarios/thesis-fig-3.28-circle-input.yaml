name: thesis-fig-3.28-circle-input
extends: thesis-fig-3.26-circle-static   # every key not given here
description: "Circular formation (radius 5 m, 0.1 rad/s) with collision avoidance (3.15), leader at (3, 3) with input (0.03, 0.02) m/s^2; Figs 3.28-3.29"
leader: {input: {kind: constant, value: [0.03, 0.02]}}
thesis: {figures: "3.28-3.29", section: "3.3.3", note: "collision-free circular formation (radius 5 m, 0.1 rad/s as elsewhere) around a leader starting at (3, 3) with constant input (0.03, 0.02) m/s^2 (practical tracking only, Remark 37). The thesis captions Fig. 3.28 'Square formation with leader input', a copy of Fig. 3.24's caption; the text describes the circle"}
