name: thesis-fig-2.19
extends: thesis-fig-2.18   # every key not given here
description: "Switching topology G1-G3, leader at constant velocity 2 m/s; Fig 2.19"
leader: {v0: [2]}
thesis: {figures: "2.19", section: "2.5.2", note: "the text's 'u0 = 2 m/s' is a velocity"}
