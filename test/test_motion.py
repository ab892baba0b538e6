"""VRED and the goal optimiser: exact reproduction at delta = 0, goal reaching, gradients,
frames, and a training run that lowers the loss."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from affordance_predictor.body import HumanBody
from affordance_predictor.motion.frames import (lerp_angle, point_to_local, point_to_world, reference, to_local,
                                                to_world, wrap_angle)
from affordance_predictor.motion.goal import GoalOptimizer
from affordance_predictor.motion.model import VRED, VREDConfig
from affordance_predictor.motion.pipeline import load_vred, motion_loss
from affordance_predictor.resources import weights_dir
from affordance_predictor.training import TrainConfig, fit


@pytest.fixture(scope="module")
def shipped():
    return load_vred(weights_dir() / "motion_vred.pt"), HumanBody.from_urdf()


@pytest.fixture(scope="module")
def history(shipped):
    body = HumanBody.from_urdf()
    rng = np.random.default_rng(3)
    q = np.repeat(body.neutral()[None], 20, 0)
    q[:, 0] = np.linspace(0.0, 0.95, 20)              # walking forward at ~1 m/s
    q[:, 6:] += rng.normal(0, 0.01, (20, 60))
    return torch.from_numpy(to_local(q[None], reference(q[-1:]))[0]).float()


@pytest.fixture(scope="module")
def reach(shipped, history):
    """An optimiser, the unconditioned wrist at the horizon and a goal 0.2 m away from it."""
    model, body = shipped
    opt = GoalOptimizer(model, body)
    with torch.no_grad():
        w0 = opt.wrist(model(history[None]))[0]
    return opt, w0, w0 + torch.tensor([0.15, -0.1, 0.1])


def test_delta_zero_reproduces_the_network_exactly(shipped, history):
    model, body = shipped
    plain = model(history[None])
    zero = model(history[None], torch.zeros(1, 30, 66))
    assert torch.equal(plain, zero)
    opt = GoalOptimizer(model, body)
    # The solver's passes (no autograd: the C loops where built) reproduce its own prediction.
    assert torch.equal(opt.rollout(opt._start(history), torch.zeros(1, 30, 66))[0], opt.predict(history))


def _decode_with_normalisation(model, h, pos, vel, delta):
    """The decoder written out on normalised features, step by step (no folding, no script)."""
    out = []
    for t in range(delta.shape[1]):
        x = torch.cat([(pos - model.pos_mean) / model.pos_std, vel / model.vel_std], -1)
        h = model.decoder(x, h)
        vel = model.out(h) * model.vel_std + delta[:, t]
        pos = pos + vel
        out.append(pos)
    return torch.stack(out, 1)


@pytest.fixture
def float32_passes(monkeypatch):
    """The network's passes with every weight in float32 (``AFFORDANCE_KERNELS=c32``): these
    tests hold the maths of the passes (the folded normalisation, the adjoint) to the plain
    decoder and to autograd; the float16 build is held to this one in ``test_kernels.py``."""
    monkeypatch.setenv("AFFORDANCE_KERNELS", "c32")


@pytest.mark.usefixtures("float32_passes")
def test_scripted_unroll_matches_the_normalised_decoder(shipped, history):
    model, _ = shipped
    h = model.encode(history[None])
    last, vel = history[-1:], history[-1:] - history[-2:-1]
    delta = torch.randn(1, 30, 66, generator=torch.Generator().manual_seed(0)) * 0.01
    with torch.no_grad():
        ours = model.decode(h, last, vel, delta)
        plain = _decode_with_normalisation(model, h, last, vel, delta)
    assert (ours - plain).abs().max() < 1e-4
    # Shorter unrolls are prefixes of the long one; too few controls is an error.
    with torch.no_grad():
        assert torch.allclose(model.decode(h, last, vel, delta, 7), ours[:, :7])
    with pytest.raises(ValueError, match="delta has 30 steps"):
        model.decode(h, last, vel, delta, 31)


@pytest.mark.usefixtures("float32_passes")
@pytest.mark.parametrize("steps", [30, 11, 1])
def test_adjoint_jacobian_matches_autograd(shipped, history, steps):
    """decode_jacobian's hand-written backward pass against autograd through decode."""
    model, _ = shipped
    g = torch.Generator().manual_seed(steps)
    h = model.encode(history[None]).detach()
    last, vel = history[-1:], history[-1:] - history[-2:-1]
    delta = torch.randn(1, 30, 66, generator=g) * 0.01
    seeds = torch.randn(3, 66, generator=g)
    dvar = delta.expand(3, -1, -1).clone().requires_grad_(True)
    states = model.decode(h.expand(3, -1), last.expand(3, -1), vel.expand(3, -1), dvar, steps)
    (expected,) = torch.autograd.grad((states[:, steps - 1] * seeds).sum(), dvar)
    ours_states, ours = model.decode_jacobian(h, last, vel, delta, steps, seeds)
    assert (ours_states[0] - states[0].detach()).abs().max() < 1e-5
    assert (ours - expected).abs().max() < 1e-5 * expected.abs().max()
    assert ours[:, steps:].abs().max() == 0 if steps < 30 else True


def test_training_gradients_reach_every_decoder_weight():
    model = VRED(VREDConfig(hidden=16))
    hist = torch.randn(2, 20, 66) * 0.1
    model(hist).square().sum().backward()
    for name in ("decoder.weight_ih", "decoder.weight_hh", "decoder.bias_ih", "decoder.bias_hh",
                 "out.weight", "out.bias"):
        grad = dict(model.named_parameters())[name].grad
        assert grad is not None and grad.abs().sum() > 0, name


def test_optimisers_lower_the_goal_distance(reach, history):
    opt, w0, goal = reach
    for result in (opt.solve_lbfgs(history, goal), opt.solve_fast(history, goal)):
        d0 = float(torch.linalg.norm(w0 - goal))
        d1 = float(torch.linalg.norm(result.wrist - goal))
        assert d1 < 0.5 * d0, (d0, d1)
        # The reported objective is the true one at the returned controls.
        with torch.no_grad():
            w = opt.wrist(opt.rollout(opt._start(history), result.delta[None]))[0]
        ref = float(opt.objective(result.delta[None], w[None], goal[None])[0])
        assert result.objective == pytest.approx(ref, rel=1e-3, abs=1e-6)


def test_fast_path_wrist_gradient_matches_finite_differences(shipped, history):
    """The Jacobian the fast path builds (Pinocchio at x_T seeding the backward pass)."""
    model, body = shipped
    opt = GoalOptimizer(model, body)
    start = opt._start(history)
    delta = torch.zeros(3, 30, 66, requires_grad=True)
    future = opt.rollout(start, delta)
    jac = torch.from_numpy(opt._residual_jacobian(future[0, -1].detach().double().numpy(), False)).float()
    (grad,) = torch.autograd.grad((future[:, -1] * jac).sum(), delta)
    g = grad.reshape(3, -1)
    rng = np.random.default_rng(0)
    for idx in rng.choice(30 * 66, 4, replace=False):
        e = torch.zeros(30 * 66)
        e[idx] = 1e-3
        with torch.no_grad():
            wp = torch.from_numpy(opt._residuals(opt.rollout(start, e.view(1, 30, 66))[:, -1].double().numpy(),
                                                 False)[0]).float()
            wm = torch.from_numpy(opt._residuals(opt.rollout(start, -e.view(1, 30, 66))[:, -1].double().numpy(),
                                                 False)[0]).float()
        fd = (wp - wm) / 2e-3
        assert torch.allclose(g[:, idx], fd, rtol=0.05, atol=2e-3), (idx, g[:, idx], fd)


def test_local_frames_round_trip():
    rng = np.random.default_rng(1)
    q = rng.normal(size=(2, 50, 66))
    ref = reference(q[:, 19])
    assert np.allclose(to_world(to_local(q, ref), ref), q)
    local = to_local(q, ref)
    assert np.allclose(local[:, 19, [0, 1, 5]], 0.0)
    p = rng.normal(size=(2, 3))
    assert np.allclose(point_to_world(point_to_local(p, ref), ref), p)


def test_wrap_angle_takes_the_short_way_round():
    a = np.array([0.0, 0.3, np.pi - 1e-9, np.pi, -np.pi, 3 * np.pi / 2, -7.0, 20.0])
    w = wrap_angle(a)
    assert np.all((w >= -np.pi) & (w < np.pi))
    # Same direction, and the nearest such angle to zero: cos and sin unchanged.
    np.testing.assert_allclose(np.cos(w), np.cos(a), atol=1e-12)
    np.testing.assert_allclose(np.sin(w), np.sin(a), atol=1e-12)
    np.testing.assert_allclose(w[[0, 1, 5]], [0.0, 0.3, -np.pi / 2], atol=1e-12)
    assert np.ndim(wrap_angle(7.0)) == 0 and np.isclose(wrap_angle(7.0), 7.0 - 2 * np.pi)
    # Interpolation the short way: from 170 deg to -170 deg through 180, not through 0.
    np.testing.assert_allclose(lerp_angle(np.radians(170), np.radians(-170), 0.5), np.pi, atol=1e-12)
    np.testing.assert_allclose(lerp_angle(0.2, 0.6, np.array([0.0, 0.25, 1.0])), [0.2, 0.3, 0.6], atol=1e-12)


def test_training_lowers_the_loss():
    torch.manual_seed(0)
    model = VRED(VREDConfig(hidden=32))
    t = torch.linspace(0, 5, 50)
    # Smooth synthetic joint motion.
    windows = torch.stack([torch.sin(t[:, None] * (1 + 0.1 * torch.arange(66)) + ph) * 0.3
                           for ph in torch.rand(64) * 6])
    model.set_normalisation(windows.reshape(-1, 66).mean(0), windows.reshape(-1, 66).std(0),
                            torch.diff(windows, dim=1).reshape(-1, 66).std(0))
    result = fit(model, motion_loss, {"window": windows}, None, TrainConfig(epochs=15, batch_size=16, lr=3e-3),
                 progress=False)
    losses = [h["train_loss"] for h in result["history"]]
    assert losses[-1] < 0.5 * losses[0], losses


def test_time_budget_stops_the_updates(reach, history):
    opt, _, goal = reach
    free = opt.solve_fast(history, goal)
    cut = opt.solve_fast(history, goal, budget_s=0.0)
    assert not free.cut and cut.cut
    # Only the start was evaluated (one forward pass, no linearisation); the result is the start.
    assert cut.evaluations == 1 and cut.iterations == 0 and torch.equal(cut.delta, torch.zeros(30, 66))
    assert free.objective < cut.objective
    assert opt.solve_fast(history, goal, budget_s=10.0).objective == free.objective


def test_goal_on_an_inner_step(shipped, history):
    """The online predictor puts the goal on the expected contact step k: the wrist gets there at
    step k, and the controls after k stay zero (they cannot help the goal)."""
    model, body = shipped
    opt = GoalOptimizer(model, body)
    with torch.no_grad():
        w0 = opt.wrist(model(history[None]), step=10)[0]
    goal = w0 + torch.tensor([0.1, 0.12, -0.05])
    for result in (opt.solve_fast(history, goal, step=10), opt.solve_lbfgs(history, goal, step=10)):
        with torch.no_grad():
            w10 = opt.fk(result.future[9:10])[0, 0]
        assert float(torch.linalg.norm(w10 - goal)) < 0.5 * float(torch.linalg.norm(w0 - goal))
        assert torch.allclose(result.wrist, w10, atol=1e-4)
        assert float(result.delta[10:].abs().max()) < 1e-6
    for bad in (0, 31):
        with pytest.raises(ValueError, match="goal step"):
            opt.solve_fast(history, goal, step=bad)


def test_ramp_controls_bend_the_prediction_late(shipped, history, reach):
    """``controls="ramp"`` weighs ||delta_t||^2 by (T + 1) / 2t: the same total compliance as the
    uniform weights, spent late in the horizon, where the network's own prediction is weakest."""
    model, body = shipped
    _, _, goal = reach
    late_over_early = {}
    for controls in ("uniform", "ramp"):
        opt = GoalOptimizer(model, body, controls=controls)
        assert float((1.0 / opt.weights).mean()) == pytest.approx(1.0)
        fast = opt.solve_fast(history, goal)
        early, late = (float(fast.delta[a:a + 10].norm()) for a in (0, 20))
        late_over_early[controls] = late / early
        for result in (fast, opt.solve_lbfgs(history, goal)):
            with torch.no_grad():
                w = opt.wrist(opt.rollout(opt._start(history), result.delta[None]))[0]
            weighted = float(opt.alpha1 * (result.delta.square().sum(-1) * opt.weights).sum()
                             + opt.alpha2 * (w - goal).square().sum())
            assert result.objective == pytest.approx(weighted, rel=1e-3, abs=1e-6)
    assert late_over_early["ramp"] > 2.0 * late_over_early["uniform"] and late_over_early["ramp"] > 1.5, \
        late_over_early
    with pytest.raises(ValueError, match="controls"):
        GoalOptimizer(model, body, controls="late")


def test_tolerance_stops_once_little_is_left_to_gain(shipped, history, reach):
    """``tolerance_m`` ends the solve once what is left is below the cost of a wrist miss of that
    size: fewer passes, the wrist within a few tolerances of the goal, and 0 the relative test alone."""
    model, body = shipped
    _, _, goal = reach
    exact = GoalOptimizer(model, body, tolerance_m=0.0).solve_fast(history, goal)
    loose = GoalOptimizer(model, body, tolerance_m=0.02)
    coarse = loose.solve_fast(history, goal)
    assert coarse.evaluations < exact.evaluations
    assert exact.objective <= coarse.objective
    assert float(torch.linalg.norm(coarse.wrist - goal)) < 0.05 < float(torch.linalg.norm(reach[1] - goal))
    # A start already within the tolerance is kept without a linearisation.
    again = loose.solve_fast(history, goal, coarse.delta)
    assert again.iterations == 0 and again.objective <= max(coarse.objective, loose.alpha2 * 0.02 ** 2)


def test_align_jacobian_reads_columns_at_equal_lags():
    from affordance_predictor.motion.goal import align_jacobian

    g = np.broadcast_to(np.arange(30.0)[None, :, None], (3, 30, 66)).reshape(3, -1)     # column t holds t
    later = align_jacobian(g, 29, 25, 30).reshape(3, 30, 66)
    assert np.array_equal(later[0, :26, 0], np.arange(4.0, 30.0))          # same lag: t + 4
    assert np.array_equal(later[:, 26:], np.zeros((3, 4, 66)))            # after the goal step
    earlier = align_jacobian(g, 10, 20, 30).reshape(3, 30, 66)
    assert float(earlier[0, 20, 0]) == 10.0 and float(earlier[0, 0, 0]) == 0.0    # longer lags: the earliest
    assert np.array_equal(earlier[:, 21:], np.zeros((3, 9, 66)))


def test_a_fitting_previous_linearisation_saves_the_adjoint_pass(reach, history):
    opt, _, goal = reach
    first = opt.solve_fast(history, goal)
    assert first.iterations >= 1 and first.jacobian is not None and first.index == opt.horizon - 1
    # The same problem from half the solution: the previous G fits, no fresh linearisation is needed.
    again = opt.solve_fast(history, goal, 0.5 * first.delta, jacobian0=(first.index, first.jacobian))
    fresh = opt.solve_fast(history, goal, 0.5 * first.delta)
    assert again.iterations == 0 and fresh.iterations >= 1
    assert again.objective <= 1.5 * fresh.objective + opt.alpha2 * opt.config.tolerance_m ** 2
    # A G of another residual (wrist and stance: 5 rows) is not used for the wrist goal alone.
    wrong = (first.index, torch.cat([first.jacobian, first.jacobian[:2]]))
    assert opt.solve_fast(history, goal, 0.5 * first.delta, jacobian0=wrong).iterations >= 1
