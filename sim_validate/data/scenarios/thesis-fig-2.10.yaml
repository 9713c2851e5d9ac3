name: thesis-fig-2.10
extends: thesis-fig-2.8   # every key not given here
description: "Leader at constant velocity 5 m/s (ramp), Figure 2.3 graph; Figs 2.10-2.11"
leader: {v0: [5]}
thesis: {figures: "2.10-2.11", section: "2.4.2"}
