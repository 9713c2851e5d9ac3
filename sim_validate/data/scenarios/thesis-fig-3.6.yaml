name: thesis-fig-3.6
description: "Fixed hexagon formation (side 2 m), leader constant velocity (2, 1) m/s; Figs 3.6-3.7"
graph: thesis-fig-3.2
gains: {theta: 11, lambda: 1, cbar: 1}
sampling: {tau_m: 0.01, tau_M: 0.13, seed: 1}
leader: {r0: [0, 0], v0: [2, 1], input: {kind: zero}}
initial: {seed: 4}
formation: {kind: constant, offsets: [[2, 0], [1, 1.7320508075688772], [-1, 1.7320508075688772], [-2, 0], [-1, -1.7320508075688772], [1, -1.7320508075688772]]}
duration: 40
output_dt: 0.01
thesis: {figures: "3.6-3.7", section: "3.2.3.1", note: "tau_m is not given (10 ms); the text prints f1 = [2, 1, 0, 0], the hexagon vertex (2, 0) is used"}
