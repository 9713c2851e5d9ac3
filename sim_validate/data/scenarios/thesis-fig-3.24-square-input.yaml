name: thesis-fig-3.24-square-input
extends: thesis-fig-3.20-square-static   # every key not given here
description: "Square formation with collision avoidance (3.15), leader input (0.03, 0.02) m/s^2; Figs 3.24-3.25"
leader: {input: {kind: constant, value: [0.03, 0.02]}}
thesis: {figures: "3.24-3.25", section: "3.3.3", note: "collision-free square formation under (3.15), leader input (0.03, 0.02) m/s^2 (practical tracking, Remark 37); Fig. 3.24 formation and distances, 3.25 tracking errors."}
