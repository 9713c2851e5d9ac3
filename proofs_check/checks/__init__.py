"""The machine checks of the thesis's proofs, one module per group of proof steps.

=======================  ==================================================================
module                   checks
=======================  ==================================================================
``symbolic``             Appendix A identities and exact solutions, decided by sympy
``numeric``              the Step 4 inequalities, over random instances
``lemmas``               Lemmas 14-18 (M-matrices, Ω, the bound on ϱ)
``switching``            Appendix B (switching topologies, the ADT threshold)
``trajectories``         claimed inequalities along simulated closed loops
``collision``            §3.3 and Appendices C-D (collision avoidance)
=======================  ==================================================================

Each module declares its checks with :func:`proofs_check.registration.check` and imports
nothing else of :mod:`proofs_check` that could import it back; :mod:`proofs_check.registry`
imports them all (which registers the checks) when the checks are first selected.
"""
