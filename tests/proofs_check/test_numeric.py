"""The quantities the Step-4 checks evaluate are the loop and the formulas synth uses.

``proofs_check.checks.numeric.Instance`` writes the control law (2.17) and the tracking-error
dynamics in the scaled coordinates of Steps 2-3 (ē_i = Γ_λ e_i, x̄_l = Δ_θ x̃_l): a deliberate second
implementation.  Here both are evaluated on random instances against the loop of
:func:`synth.certify.loop.consensus_loop` mapped back to the original coordinates.  Tolerance:
relative 1e-12 of the largest term — the two sides differ by a diagonal scaling and the order
of a few sums (rounding near 1e-15 of the terms' size); a gain c̄ changed by 1e-9 fails.
"""

import numpy as np
import pytest

from proofs_check.checks import numeric
from synth.certify.loop import consensus_loop, link_weights
from synth.riccati import observer_controller_matrices

AGREEMENT = 1e-12


def _state(inst):
    """ξ = (e, x̃_l) of synth's loop for the instance's scaled errors."""
    Gamma = np.diag([inst.lam**2, inst.lam])
    Delta = np.diag([1.0, 1.0 / inst.theta])
    links = sorted(link_weights(inst.net))
    e = [np.linalg.solve(Gamma, inst.eb[i]) for i in range(inst.N)]
    x = [np.linalg.solve(Delta, inst.xb[link]) for link in links]
    return np.concatenate(e + x), Gamma


@pytest.mark.parametrize("seed", range(20))
def test_the_instance_loop_is_synths_loop(seed, tweak=0.0):
    inst = numeric.Instance(np.random.default_rng([7, seed]))
    assert sorted(link_weights(inst.net)) == inst.links
    system = consensus_loop(inst.net, inst.theta, inst.lam, inst.cbar * (1 + tweak), "full")
    xi, Gamma = _state(inst)
    N = inst.N
    # u_i is the velocity row of follower i's tracking error (B = [0; 1], A's second row 0)
    u_synth = system.A[1:2 * N:2] @ xi
    u_inst = np.array([inst.u(j) for j in range(1, N + 1)])
    scale = np.abs(system.A[1:2 * N:2] * xi).max()
    assert np.abs(u_synth - u_inst).max() <= AGREEMENT * scale
    # and the tracking-error dynamics of Step 3: d/dt ē_i = Γ_λ ė_i
    edot = (system.A[:2 * N] @ xi + system.D[:2 * N, 0] * inst.u0[0]).reshape(N, 2)
    parts = sum(numeric._eta_c_dot_terms(inst))
    scale = max(np.abs(parts).max(), np.abs(Gamma @ edot.T).max())
    assert np.abs(parts - (Gamma @ edot.T).T).max() <= AGREEMENT * scale


def test_a_changed_gain_is_caught():
    with pytest.raises(AssertionError):
        test_the_instance_loop_is_synths_loop(0, tweak=1e-9)


def test_the_step_4_matrices_are_synths():
    mats = observer_controller_matrices(1)
    for mine, theirs in ((numeric.P, mats.P), (numeric.Q, mats.Q), (numeric.K_o, mats.K_o),
                         (numeric.K_c, mats.K_c)):
        assert mine is theirs
    # ||K_o|| = ||K_c|| = sqrt(5) (K_o = [2; 1], K_c = [1 2], (A.2)-(A.3)), to rounding
    assert numeric.K_O_NORM == pytest.approx(5**0.5, rel=1e-15)
    assert numeric.K_C_NORM == pytest.approx(5**0.5, rel=1e-15)
