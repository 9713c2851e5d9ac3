name: thesis-fig-3.26-circle-static-no-repulsion
description: "Circular formation without repulsion (3.7 alone), static leader at (3, 3): agents collide (cf. Fig. 3.16)"
graph: thesis-fig-3.18
gains: {theta: 10, lambda: 0.6, cbar: 1}
sampling: {tau_m: 0.01, tau_M: 0.2, seed: 2}
leader: {r0: [3, 3], v0: [0, 0], input: {kind: zero}}
initial: {r: [[-8, -5.5], [-6, 0], [-4.5, 5], [-6, 8]], v: [[0.3, 0.1], [-0.2, 0.1], [0.3, -0.1], [0.2, 0]]}
formation: {kind: circular, radius: 5, rate: 0.1}
collision: {R: 2, r: 0.25, repulsion: false, force: false}
duration: 60
output_dt: 0.01
thesis: {figures: "3.16 (analogue), 3.26-3.27 without repulsion", section: "3.3.3", note: "the circle scenario of Figs 3.26-3.27 under (3.7) alone (no repulsion): agents collide during the transient, as Fig. 3.16 shows for the formation of Fig. 3.4"}
