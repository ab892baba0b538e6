"""The C loops (motion/_kernels.c) against the TorchScript functions they replace at run time."""

import os
import subprocess
import sys

import pytest
import torch

from affordance_predictor.models import load_vred
from affordance_predictor.motion import kernels
from affordance_predictor.resources import weights_dir

pytestmark = pytest.mark.skipif(not kernels.available() and not os.environ.get("AFFORDANCE_REQUIRE_KERNELS"),
                                reason="the C kernels are not built (no C compiler at install time)")


@pytest.fixture(scope="module")
def net():
    model = load_vred(weights_dir() / "motion_vred.pt")
    for p in model.parameters():
        p.requires_grad_(False)
    return model


def _inputs(seed=0, batch=2):
    g = torch.Generator().manual_seed(seed)
    history = torch.cumsum(torch.randn(batch, 20, 66, generator=g) * 0.01, 1)
    delta = torch.randn(batch, 30, 66, generator=g) * 0.003
    return history, delta


def test_the_kernels_are_built():
    # The package is installed with a C compiler here (as CI does): the extension must be there.
    assert kernels.available(), "affordance_predictor.motion._kernels did not build"


def test_encoder_and_unroll_agree_with_torchscript(net, monkeypatch):
    history, delta = _inputs()
    with torch.no_grad():
        h_c = net.encode(history)
        states_c = net.decode(h_c, history[:, -1], history[:, -1] - history[:, -2], delta, 25)
        plain_c = net(history)
        monkeypatch.setattr(kernels, "available", lambda: False)
        h_t = net.encode(history)
        states_t = net.decode(h_t, history[:, -1], history[:, -1] - history[:, -2], delta, 25)
        plain_t = net(history)
    assert states_c.shape == (2, 25, 66)
    assert torch.allclose(h_c, h_t, atol=2e-5)
    assert torch.allclose(states_c, states_t, atol=2e-5)
    assert torch.allclose(plain_c, plain_t, atol=2e-5)
    assert not torch.equal(states_c, plain_c[:, :25])      # the controls were applied


@pytest.mark.parametrize("seeds_rows", [1, 3, 5, 6])
def test_taped_unroll_and_adjoint_agree_with_torchscript(net, monkeypatch, seeds_rows):
    history, delta = _inputs(1)
    h = net.encode(history[:1])
    last, vel = history[:1, -1], history[:1, -1] - history[:1, -2]
    seeds = torch.randn(seeds_rows, 66, generator=torch.Generator().manual_seed(2))
    states_c, tapes_c = net.decode_taped(h, last, vel, delta, 22)
    grad_c = net.adjoint(tapes_c[1], seeds)
    monkeypatch.setattr(kernels, "available", lambda: False)
    states_t, tapes_t = net.decode_taped(h, last, vel, delta, 22)
    grad_t = net.adjoint(tapes_t[1], seeds)
    assert torch.allclose(states_c, states_t, atol=2e-5)
    assert grad_c.shape == grad_t.shape == (seeds_rows, 30, 66)
    assert torch.equal(grad_c[:, 22:], torch.zeros(seeds_rows, 8, 66))     # no effect after the goal step
    scale = float(grad_t.abs().max())
    assert float((grad_c - grad_t).abs().max()) <= 1e-5 * scale


def test_the_adjoint_is_the_gradient_of_the_unroll(net):
    """Checked against autograd through the TorchScript unroll (the reference of both)."""
    history, delta = _inputs(3, 1)
    h = net.encode(history)
    last, vel = history[:, -1], history[:, -1] - history[:, -2]
    seeds = torch.randn(3, 66, generator=torch.Generator().manual_seed(4))
    _, tapes = net.decode_taped(h, last, vel, delta, 30)
    grad = net.adjoint(tapes[0], seeds)
    d = delta.clone().requires_grad_(True)
    states = net.decode(h, last, vel, d, 30)              # autograd: the TorchScript function
    for k in range(3):
        (auto,) = torch.autograd.grad((states[0, -1] * seeds[k]).sum(), d, retain_graph=True)
        assert torch.allclose(grad[k], auto[0], atol=1e-5 * float(auto.abs().max()))


def test_training_still_differentiates_through_torchscript(net):
    history, delta = _inputs(5, 1)
    d = delta.clone().requires_grad_(True)
    out = net(history, d)
    assert out.requires_grad
    out.sum().backward()
    assert d.grad is not None and torch.isfinite(d.grad).all()


def test_the_torch_fallback_is_chosen_by_environment():
    code = ("from affordance_predictor.motion import kernels; print(kernels.available())")
    env = dict(os.environ, AFFORDANCE_KERNELS="torch")
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"


def test_solver_results_agree_with_and_without_the_kernels(shipped_optimizer_inputs, monkeypatch):
    opt, history, goal = shipped_optimizer_inputs
    fast_c = opt.solve_fast(history, goal)
    monkeypatch.setattr(kernels, "available", lambda: False)
    fast_t = opt.solve_fast(history, goal)
    assert abs(fast_c.objective - fast_t.objective) <= 1e-3 * max(fast_t.objective, 1e-4)
    assert torch.allclose(fast_c.future, fast_t.future, atol=1e-3)


@pytest.fixture
def shipped_optimizer_inputs(net):
    from affordance_predictor.body import HumanBody
    from affordance_predictor.motion.goal import GoalOptimizer

    opt = GoalOptimizer(net, HumanBody.from_urdf())
    history, _ = _inputs(7, 1)
    with torch.no_grad():
        w0 = opt.wrist(net(history))[0]
    return opt, history[0], w0 + torch.tensor([0.15, -0.1, 0.1])
