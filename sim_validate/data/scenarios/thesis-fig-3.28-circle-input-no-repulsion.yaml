name: thesis-fig-3.28-circle-input-no-repulsion
extends: thesis-fig-3.28-circle-input   # every key not given here
description: "Circular formation without repulsion (3.7 alone), leader input (0.03, 0.02) m/s^2: agents collide (cf. Fig. 3.16)"
collision: {repulsion: false}
thesis: {figures: "3.16 (analogue), 3.28-3.29 without repulsion", section: "3.3.3", note: "the circle scenario of Figs 3.28-3.29 under (3.7) alone (no repulsion): agents collide during the transient, as Fig. 3.16 shows for the formation of Fig. 3.4"}
