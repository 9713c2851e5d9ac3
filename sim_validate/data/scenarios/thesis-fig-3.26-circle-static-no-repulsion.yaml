name: thesis-fig-3.26-circle-static-no-repulsion
extends: thesis-fig-3.26-circle-static   # every key not given here
description: "Circular formation without repulsion (3.7 alone), static leader at (3, 3): agents collide (cf. Fig. 3.16)"
collision: {repulsion: false}
thesis: {figures: "3.16 (analogue), 3.26-3.27 without repulsion", section: "3.3.3", note: "the circle scenario of Figs 3.26-3.27 under (3.7) alone (no repulsion): agents collide during the transient, as Fig. 3.16 shows for the formation of Fig. 3.4"}
