# The only source of the data of §3.3.3.1: sim_validate.collision reads its graph, gains,
# sampling, initial states, offsets and radii (square_scenario, SQUARE_INITIAL,
# SQUARE_OFFSETS, THESIS_R, THESIS_r).
name: thesis-fig-3.20-square-static
description: "Square formation with collision avoidance (3.15), static leader; Figs 3.20-3.23"
graph: thesis-fig-3.18
gains: {theta: 10, lambda: 0.6, cbar: 1}
sampling: {tau_m: 0.01, tau_M: 0.2, seed: 2}
leader: {r0: [0, 0], v0: [0, 0], input: {kind: zero}}
initial: {r: [[-8, -5.5], [-6, 0], [-4.5, 5], [-6, 8]], v: [[0.3, 0.1], [-0.2, 0.1], [0.3, -0.1], [0.2, 0]]}
formation: {kind: constant, offsets: [[6, 6], [6, -6], [-6, 6], [-6, -6]]}
collision: {R: 2, r: 0.25, repulsion: true, force: false}
duration: 60
output_dt: 0.01
thesis: {figures: "3.20-3.23", section: "3.3.3", note: "collision-free square formation under (3.15), static leader at (0, 0); Fig. 3.20 formation, 3.21 follower 1, 3.22 distances, 3.23 tracking errors. Observers start from zero estimates (not given); the sampling seed is arbitrary"}
