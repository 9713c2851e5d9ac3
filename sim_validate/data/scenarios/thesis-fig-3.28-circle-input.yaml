name: thesis-fig-3.28-circle-input
description: "Circular formation (radius 5 m, 0.1 rad/s) with collision avoidance (3.15), leader at (3, 3) with input (0.03, 0.02) m/s^2; Figs 3.28-3.29"
graph: thesis-fig-3.18
gains: {theta: 10, lambda: 0.6, cbar: 1}
sampling: {tau_m: 0.01, tau_M: 0.2, seed: 2}
leader: {r0: [3, 3], v0: [0, 0], input: {kind: constant, value: [0.03, 0.02]}}
initial: {r: [[-8, -5.5], [-6, 0], [-4.5, 5], [-6, 8]], v: [[0.3, 0.1], [-0.2, 0.1], [0.3, -0.1], [0.2, 0]]}
formation: {kind: circular, radius: 5, rate: 0.1}
collision: {R: 2, r: 0.25, repulsion: true, force: false}
duration: 60
output_dt: 0.01
thesis: {figures: "3.28-3.29", section: "3.3.3", note: "collision-free circular formation (radius 5 m, 0.1 rad/s as elsewhere) around a leader starting at (3, 3) with constant input (0.03, 0.02) m/s^2 (practical tracking only, Remark 37). The thesis captions Fig. 3.28 'Square formation with leader input', a copy of Fig. 3.24's caption; the text describes the circle"}
