name: thesis-fig-2.18
description: "Switching topology G1-G3 (substitutes for Fig. 2.16), static leader; Fig 2.18"
graphs: [thesis-fig-2.16]
gains: {theta: 10, lambda: 0.7, cbar: 1.6}
sampling: {tau_m: 0.01, tau_M: 0.2, seed: 1}
leader: {r0: [0], v0: [0], input: {kind: zero}}
initial: {seed: 5}
switching: {dwell: 1.0, average_dwell: 2.0, chatter: 1, seed: 7}
duration: 30
output_dt: 0.01
thesis: {figures: "2.18", section: "2.5.2", note: "the switching signal of Fig. 2.17 was lost; a signal with dwell time 1 s is generated"}
