name: thesis-fig-3.26-circle-static
description: "Circular formation (radius 5 m, 0.1 rad/s) with collision avoidance (3.15), static leader at (3, 3); Figs 3.26-3.27"
graph: thesis-fig-3.18
gains: {theta: 10, lambda: 0.6, cbar: 1}
sampling: {tau_m: 0.01, tau_M: 0.2, seed: 2}
leader: {r0: [3, 3], v0: [0, 0], input: {kind: zero}}
initial: {r: [[-8, -5.5], [-6, 0], [-4.5, 5], [-6, 8]], v: [[0.3, 0.1], [-0.2, 0.1], [0.3, -0.1], [0.2, 0]]}
formation: {kind: circular, radius: 5, rate: 0.1}
collision: {R: 2, r: 0.25, repulsion: true, force: false}
duration: 60
output_dt: 0.01
thesis: {figures: "3.26-3.27", section: "3.3.3", note: "collision-free circular formation (radius 5 m, 0.1 rad/s as elsewhere: the thesis gives no rate, phases 2 pi (i - 1)/4) around a static leader at (3, 3); Fig. 3.26 formation and distances, 3.27 tracking errors. The initial states are those of section 3.3.3"}
