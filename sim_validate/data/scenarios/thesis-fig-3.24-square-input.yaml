name: thesis-fig-3.24-square-input
description: "Square formation with collision avoidance (3.15), leader input (0.03, 0.02) m/s^2; Figs 3.24-3.25"
graph: thesis-fig-3.18
gains: {theta: 10, lambda: 0.6, cbar: 1}
sampling: {tau_m: 0.01, tau_M: 0.2, seed: 2}
leader: {r0: [0, 0], v0: [0, 0], input: {kind: constant, value: [0.03, 0.02]}}
initial: {r: [[-8, -5.5], [-6, 0], [-4.5, 5], [-6, 8]], v: [[0.3, 0.1], [-0.2, 0.1], [0.3, -0.1], [0.2, 0]]}
formation: {kind: constant, offsets: [[6, 6], [6, -6], [-6, 6], [-6, -6]]}
collision: {R: 2, r: 0.25, repulsion: true, force: false}
duration: 60
output_dt: 0.01
thesis: {figures: "3.24-3.25", section: "3.3.3", note: "collision-free square formation under (3.15), leader input (0.03, 0.02) m/s^2 (practical tracking, Remark 37); Fig. 3.24 formation and distances, 3.25 tracking errors."}
