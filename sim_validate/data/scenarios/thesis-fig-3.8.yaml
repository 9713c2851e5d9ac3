name: thesis-fig-3.8
extends: thesis-fig-3.4   # every key not given here
description: "Fixed hexagon formation (side 2 m), leader constant input (0.03, 0.02) m/s^2; Figs 3.8-3.9"
leader: {input: {kind: constant, value: [0.03, 0.02]}}
thesis: {figures: "3.8-3.9", section: "3.2.3.1", note: "tau_m is not given (10 ms); the text prints f1 = [2, 1, 0, 0], the hexagon vertex (2, 0) is used"}
