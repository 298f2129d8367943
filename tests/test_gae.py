"""GAE: a hand-derived example and agreement with an independent NumPy loop."""
from __future__ import annotations

import numpy as np
import pytest

from ppo_jax import gae


def test_gae_hand_example():
    # One env, five steps, γ = λ = 0.5 (γλ = 0.25). Step 1 terminates (its next value 9 must be
    # ignored); step 2 is truncated and bootstraps from V(final obs) = 2, not from v[3] = 1.
    #   δ0 = 1 + 0.5·1 − 0.5 = 1      δ1 = 2 + 0 − 1 = 1      δ2 = 1 + 0.5·2 − 0.5 = 1.5
    #   δ3 = 1 + 0.5·1 − 1 = 0.5      δ4 = 1 + 0.5·2 − 1 = 1
    #   A4 = δ4 = 1 (end of rollout)  A3 = 0.5 + 0.25·1 = 0.75
    #   A2 = δ2 = 1.5 (truncated: no carry from A3)
    #   A1 = δ1 = 1 (terminal)        A0 = 1 + 0.25·A1 = 1.25
    #   targets = A + v = [1.75, 2, 2, 1.75, 2]
    col = lambda *xs: np.array(xs, np.float32)[:, None]
    adv, targets = gae(rewards=col(1, 2, 1, 1, 1), values=col(0.5, 1, 0.5, 1, 1),
                       next_values=col(1, 9, 2, 1, 2), terminations=col(0, 1, 0, 0, 0),
                       truncations=col(0, 0, 1, 0, 0), gamma=0.5, lam=0.5)
    np.testing.assert_array_equal(np.asarray(adv)[:, 0], [1.25, 1.0, 1.5, 0.75, 1.0])
    np.testing.assert_array_equal(np.asarray(targets)[:, 0], [1.75, 2.0, 2.0, 1.75, 2.0])


def _random_rollout(seed, T=24, B=6):
    """Random [T, B] data with terminations and truncations mixed, consistent like a rollout's.

    next_values[t] is v[t+1] inside an episode, an independent bootstrap value at a truncation
    and at the last step, and garbage (that must be ignored) at a termination.
    """
    rng = np.random.default_rng(seed)
    rewards = rng.normal(size=(T, B))
    values = rng.normal(size=(T, B))
    term = (rng.random((T, B)) < 0.12).astype(float)
    trunc = ((rng.random((T, B)) < 0.12) & (term == 0)).astype(float)
    term[3, 0], trunc[3, 0] = 1.0, 0.0   # terminal, truncation flag 0
    term[5, 1], trunc[5, 1] = 0.0, 1.0   # truncated: bootstrap from V(final obs)
    term[6, 1], trunc[6, 1] = 0.0, 0.0
    next_values = np.concatenate([values[1:], rng.normal(size=(1, B))])
    next_values = np.where(trunc > 0, rng.normal(size=(T, B)), next_values)
    next_values = np.where(term > 0, 1e3 * rng.normal(size=(T, B)), next_values)
    return [x.astype(np.float32) for x in (rewards, values, next_values, term, trunc)]


def _gae_loop(rewards, values, next_values, term, trunc, gamma, lam):
    """GAE written step by step in float64, one env at a time."""
    T, B = rewards.shape
    adv = np.zeros((T, B))
    for b in range(B):
        running = 0.0
        for t in reversed(range(T)):
            bootstrap = 0.0 if term[t, b] else float(next_values[t, b])
            delta = float(rewards[t, b]) + gamma * bootstrap - float(values[t, b])
            if term[t, b] or trunc[t, b]:
                running = delta  # the episode ends here: nothing flows back from step t + 1
            else:
                running = delta + gamma * lam * running
            adv[t, b] = running
    return adv, adv + values


@pytest.mark.parametrize("gamma, lam", [(0.99, 0.95), (0.9, 0.0), (0.5, 0.7), (1.0, 1.0)])
@pytest.mark.parametrize("seed", [0, 1])
def test_gae_matches_numpy_loop(seed, gamma, lam):
    data = _random_rollout(seed)
    assert data[3].sum() > 2 and data[4].sum() > 2
    adv, targets = gae(*data, gamma, lam)
    ref_adv, ref_targets = _gae_loop(*data, gamma, lam)
    # float32 against float64: sums of ≤ 24 terms of size ~1 (~1e3 garbage never enters).
    np.testing.assert_allclose(np.asarray(adv), ref_adv, rtol=1e-5, atol=1e-5)
    np.testing.assert_allclose(np.asarray(targets), ref_targets, rtol=1e-5, atol=1e-5)


def test_gae_lambda_one_is_return_to_go():
    # With λ = 1 the target is the discounted return to the episode's end (or the rollout's),
    # plus γⁿ·V(bootstrap) when that end is a truncation or the rollout's last step.
    gamma = 0.9
    rewards, values, next_values, term, trunc = _random_rollout(2)
    T, B = rewards.shape
    expected = np.zeros((T, B))
    for b in range(B):
        for t in range(T):
            ret, k = 0.0, t
            while True:
                ret += gamma ** (k - t) * rewards[k, b]
                if term[k, b]:
                    break
                if trunc[k, b] or k == T - 1:
                    ret += gamma ** (k - t + 1) * next_values[k, b]
                    break
                k += 1
            expected[t, b] = ret
    _, targets = gae(rewards, values, next_values, term, trunc, gamma, 1.0)
    np.testing.assert_allclose(np.asarray(targets), expected, rtol=1e-5, atol=1e-5)


def test_gae_brax_forms_hand_example():
    # The hand example above with Brax PPO's two forms (γ = λ = 0.5, so γ(1 − λ) = 0.25).
    # trunc_bootstrap 0: step 2's δ is 0, so A2 = 0 and its target is v2 = 0.5.
    # next_target 1: A'_t = δ_t + γ(1 − done_t)·A_{t+1}, A the λ-advantage [1.25, 1, 0, 0.75, 1]:
    #   A'4 = 1   A'3 = 0.5 + 0.5·1 = 1   A'2 = 0 (truncated)   A'1 = 1 (terminal)   A'0 = 1 + 0.5·1 = 1.5
    col = lambda *xs: np.array(xs, np.float32)[:, None]
    data = dict(rewards=col(1, 2, 1, 1, 1), values=col(0.5, 1, 0.5, 1, 1), next_values=col(1, 9, 2, 1, 2),
                terminations=col(0, 1, 0, 0, 0), truncations=col(0, 0, 1, 0, 0), gamma=0.5, lam=0.5)
    adv, targets = gae(**data, trunc_bootstrap=0.0)
    np.testing.assert_array_equal(np.asarray(adv)[:, 0], [1.25, 1.0, 0.0, 0.75, 1.0])
    np.testing.assert_array_equal(np.asarray(targets)[:, 0], [1.75, 2.0, 0.5, 1.75, 2.0])
    adv, targets = gae(**data, trunc_bootstrap=0.0, next_target=1.0)
    np.testing.assert_array_equal(np.asarray(adv)[:, 0], [1.5, 1.0, 0.0, 1.0, 1.0])
    np.testing.assert_array_equal(np.asarray(targets)[:, 0], [1.75, 2.0, 0.5, 1.75, 2.0])


def _brax_form(rewards, values, next_values, term, trunc, gamma, lam):
    """Brax PPO's targets and advantages as its docs define them, in float64 one env at a time:
    vs_t = v_t + m_t·(δ_t + γλ(1 − term_t)·(vs_{t+1} − v_{t+1})), with the truncation mask m and
    the accumulation restarting after any episode end; advantage r_t + γ(1 − term_t)·vs_{t+1} − v_t,
    times m_t, vs_{t+1} the λ-return of the next step (the bootstrap value after the last)."""
    T, B = rewards.shape
    vs, adv = np.zeros((T, B)), np.zeros((T, B))
    for b in range(B):
        for t in reversed(range(T)):
            ends = term[t, b] or trunc[t, b] or t == T - 1
            next_vs = float(next_values[t, b]) if ends else vs[t + 1, b]
            next_v = float(next_values[t, b]) if ends else float(values[t + 1, b])
            keep = 0.0 if term[t, b] else gamma
            delta = (rewards[t, b] + keep * next_v - values[t, b]) * (1 - trunc[t, b])
            acc = 0.0 if ends else vs[t + 1, b] - values[t + 1, b]
            vs[t, b] = values[t, b] + delta + keep * lam * acc * (1 - trunc[t, b])
            adv[t, b] = (rewards[t, b] + keep * next_vs - values[t, b]) * (1 - trunc[t, b])
    return adv, vs


@pytest.mark.parametrize("gamma, lam", [(0.97, 0.95), (0.5, 0.7)])
def test_gae_brax_forms_match_their_definition(gamma, lam):
    data = _random_rollout(3)
    adv, targets = gae(*data, gamma, lam, trunc_bootstrap=0.0, next_target=1.0)
    ref_adv, ref_targets = _brax_form(*data, gamma, lam)
    np.testing.assert_allclose(np.asarray(adv), ref_adv, rtol=1e-5, atol=1e-5)
    np.testing.assert_allclose(np.asarray(targets), ref_targets, rtol=1e-5, atol=1e-5)
    # the defaults are GAE's, unchanged
    base = gae(*data, gamma, lam)
    again = gae(*data, gamma, lam, 1.0, 0.0)
    np.testing.assert_array_equal(np.asarray(base[0]), np.asarray(again[0]))
