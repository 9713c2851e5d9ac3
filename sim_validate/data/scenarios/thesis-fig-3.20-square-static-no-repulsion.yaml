name: thesis-fig-3.20-square-static-no-repulsion
extends: thesis-fig-3.20-square-static   # every key not given here
description: "Square formation without repulsion (3.7 alone), static leader: agents collide (cf. Fig. 3.16)"
collision: {repulsion: false}
thesis: {figures: "3.16 (analogue), 3.20-3.23 without repulsion", section: "3.3.3", note: "the square scenario of Figs 3.20-3.23 under (3.7) alone (no repulsion): agents collide during the transient, as Fig. 3.16 shows for the formation of Fig. 3.4"}
