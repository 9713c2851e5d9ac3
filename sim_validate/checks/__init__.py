"""Checks of claimed bounds along simulated trajectories: each reads a certificate of
:mod:`synth` and states what it claims of a run of the core.

* :mod:`sim_validate.checks.design` — the simulation check of ``synth gains``'s design card (the
  ``simulation`` validator of the entry-point group ``synth.validators``): seeded asynchronous
  runs of the recommended gains against the certified decay rate;
* :mod:`sim_validate.checks.switching` — the switching certificate of :mod:`synth.switched`
  along runs with switching topologies (the envelope ratio ``ρ(t) <= 1``);
* :mod:`sim_validate.checks.tube` — the certified collision tube of :mod:`synth.tube` for a
  scenario's initial state (the bound that ``sim-validate run`` compares with the simulated
  inter-agent distances).
"""
