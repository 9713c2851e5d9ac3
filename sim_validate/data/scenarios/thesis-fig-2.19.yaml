name: thesis-fig-2.19
description: "Switching topology G1-G3, leader at constant velocity 2 m/s; Fig 2.19"
graphs: [thesis-fig-2.16]
gains: {theta: 10, lambda: 0.7, cbar: 1.6}
sampling: {tau_m: 0.01, tau_M: 0.2, seed: 1}
leader: {r0: [0], v0: [2], input: {kind: zero}}
initial: {seed: 5}
switching: {dwell: 1.0, average_dwell: 2.0, chatter: 1, seed: 7}
duration: 30
output_dt: 0.01
thesis: {figures: "2.19", section: "2.5.2", note: "the text's 'u0 = 2 m/s' is a velocity"}
