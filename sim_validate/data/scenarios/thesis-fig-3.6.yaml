name: thesis-fig-3.6
extends: thesis-fig-3.4   # every key not given here
description: "Fixed hexagon formation (side 2 m), leader constant velocity (2, 1) m/s; Figs 3.6-3.7"
leader: {v0: [2, 1]}
thesis: {figures: "3.6-3.7", section: "3.2.3.1", note: "tau_m is not given (10 ms); the text prints f1 = [2, 1, 0, 0], the hexagon vertex (2, 0) is used"}
