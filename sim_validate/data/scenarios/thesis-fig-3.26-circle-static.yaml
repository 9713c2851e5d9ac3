name: thesis-fig-3.26-circle-static
extends: thesis-fig-3.20-square-static   # every key not given here
description: "Circular formation (radius 5 m, 0.1 rad/s) with collision avoidance (3.15), static leader at (3, 3); Figs 3.26-3.27"
leader: {r0: [3, 3]}
formation: {kind: circular, radius: 5, rate: 0.1}
thesis: {figures: "3.26-3.27", section: "3.3.3", note: "collision-free circular formation (radius 5 m, 0.1 rad/s as elsewhere: the thesis gives no rate, phases 2 pi (i - 1)/4) around a static leader at (3, 3); Fig. 3.26 formation and distances, 3.27 tracking errors. The initial states are those of section 3.3.3"}
