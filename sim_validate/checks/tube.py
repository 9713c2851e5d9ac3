"""The certified collision tube of a scenario (:mod:`synth.tube`), from its initial state.

:func:`collision_tube` reads what the certificate needs from a
:class:`~sim_validate.scenario.Scenario` — the graph and gains, the sampling bounds, the leader's
input bound δ_0, the initial formation errors ``(r_i - r_0 - f_i, v_i - v_0)`` and observer
errors ``(r_j - r̂_l, v_j - v̂_l)`` (links in :class:`~sim_validate.model.LoopModel`'s order,
which is :func:`synth.certify.loop.consensus_loop`'s), the formation offsets and the
collision radii — and returns a :class:`synth.tube.TubeCertificate`, or None when the
scenario has no collision section.  The rotating formation of §3.2.3.2 is a rigid rotation
about the leader, so its slot distances are those at t = 0; scenarios the theorem does not
cover (switching topologies, user-defined time-varying offsets) get a "not certified"
certificate that says why.
"""

import numpy as np

from synth.tube import TubeCertificate, tube_certificate

from ..model import LoopModel
from ..scenario import Scenario

__all__ = ["collision_tube"]


def collision_tube(scenario: Scenario, method: str = "wirtinger") -> TubeCertificate | None:
    """The :class:`synth.tube.TubeCertificate` of ``scenario`` (None without collisions)."""
    col = scenario.collision
    if col is None:
        return None
    threshold = float(col.R if col.repulsion else 2 * col.r)
    if len(scenario.networks) != 1:
        return TubeCertificate(False, "switching topologies are not covered by the tube "
                               "certificate", threshold, method=method)
    if scenario.formation.kind not in ("none", "constant", "circular"):
        return TubeCertificate(False, f"a {scenario.formation.kind} formation is not covered by "
                               "the tube certificate (its slot distances may change with time)",
                               threshold, method=method)
    net = scenario.networks[0]
    N, m = scenario.r_init.shape
    f_r, f_v = scenario.formation.offsets(0.0, N, m)
    g = scenario.gains
    model = LoopModel([net], g)
    e0 = np.stack([scenario.r_init - scenario.leader_r0 - f_r,
                   scenario.v_init - scenario.leader_v0 - f_v], axis=1)
    r_all = np.vstack([scenario.leader_r0, scenario.r_init])   # agent 0 is the leader
    v_all = np.vstack([scenario.leader_v0, scenario.v_init])
    senders = np.asarray(model.senders)
    xt0 = np.stack([r_all[senders] - scenario.rhat_init, v_all[senders] - scenario.vhat_init],
                   axis=1)
    return tube_certificate(net, g.theta, g.lam, g.cbar, scenario.tau_M, scenario.tau_m, e0,
                            xt0, f_r, col.R, col.r, repulsion=col.repulsion,
                            delta0=scenario.leader_input.delta0, method=method)
