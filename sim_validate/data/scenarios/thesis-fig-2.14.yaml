name: thesis-fig-2.14
extends: thesis-fig-2.12   # every key not given here
description: "Sinusoidal leader input with the second gain set theta = 8, lambda = 0.8; Figs 2.14-2.15"
gains: {theta: 8, lambda: 0.8}
thesis: {figures: "2.14-2.15", section: "2.4.2", note: "larger final error than thesis-fig-2.12, as (2.23) predicts qualitatively"}
