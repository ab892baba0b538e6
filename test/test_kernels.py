"""The C loops (motion/_kernels.c) against the TorchScript functions they replace at run time.

Their float32 build is held to the TorchScript functions (the same maths); the float16-weight
build (the default where the CPU has F16C) to the float32 one, within what storing a weight in
float16 (2^-11 of itself) may move the result.
"""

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


@pytest.fixture(autouse=True)
def float32(monkeypatch):
    """Every test here runs the float32 build unless it asks for another (``half_net``)."""
    monkeypatch.setenv("AFFORDANCE_KERNELS", "c32")


needs_half = pytest.mark.skipif(not kernels.half_available(),
                                reason="no float16 build on this CPU (x86-64 with AVX2, FMA and F16C)")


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


@needs_half
def test_the_float16_build_is_the_default_where_the_cpu_has_it(monkeypatch):
    monkeypatch.delenv("AFFORDANCE_KERNELS")
    assert kernels.precision() == "c16"
    monkeypatch.setenv("AFFORDANCE_KERNELS", "c32")
    assert kernels.precision() == "c32"
    monkeypatch.setenv("AFFORDANCE_KERNELS", "torch")
    assert kernels.precision() == "torch"


def test_an_unknown_kernels_setting_says_what_to_use(monkeypatch):
    monkeypatch.setenv("AFFORDANCE_KERNELS", "fast")
    with pytest.raises(ValueError, match="c32"):
        kernels.available()


@needs_half
def test_float16_weights_are_stored_in_float16_and_the_output_layer_in_float32(net, monkeypatch):
    monkeypatch.setenv("AFFORDANCE_KERNELS", "c")
    c = net._kernels()
    assert c.half
    assert c.wt_ih.dtype == c.wt_hh.dtype == c.et_hh.dtype == c.w_ih.dtype == torch.float16
    assert c.wt_out.dtype == c.w_out.dtype == c.b_ih.dtype == torch.float32
    # The float32 build's weights are kept apart: switching back gives float32 again.
    monkeypatch.setenv("AFFORDANCE_KERNELS", "c32")
    assert net._kernels().wt_hh.dtype == torch.float32


@needs_half
def test_float16_passes_stay_within_float16_rounding_of_float32(net, monkeypatch):
    """A weight stored in float16 is off by up to 2^-11 (5e-4) of itself. Through the encoder and
    30 decoder steps the states may move by a few 1e-4 of their own scale at most, and by 1e-5 on
    average; the adjoint's gradients by 1e-3 of theirs."""
    history, delta = _inputs(0, 8)
    runs = {}
    for choice in ("c32", "c"):
        monkeypatch.setenv("AFFORDANCE_KERNELS", choice)
        with torch.no_grad():
            h = net.encode(history)
            states = net.decode(h, history[:, -1], history[:, -1] - history[:, -2], delta, 30)
            taped, tapes = net.decode_taped(h[:1], history[:1, -1], history[:1, -1] - history[:1, -2], delta[:1], 30)
            grad = net.adjoint(tapes[0], torch.randn(5, 66, generator=torch.Generator().manual_seed(2)))
        runs[choice] = (h, states, taped, grad)
    (h32, s32, t32, g32), (h16, s16, t16, g16) = runs["c32"], runs["c"]
    assert not torch.equal(s16, s32)                        # the float16 build did run
    moved = float((s32[:, -1] - history[:, -1]).abs().mean())  # how far 30 steps take a state
    err = (s16 - s32).abs()
    assert float(err.mean()) <= 1e-3 * moved
    assert float(err.max()) <= 1e-2 * moved
    assert float((h16 - h32).abs().max()) <= 2e-2           # hidden units lie in (-1, 1)
    assert torch.allclose(t16, s16[:1], atol=1e-6)          # taped and plain unroll: the same build
    assert float((g16 - g32).abs().max()) <= 5e-3 * float(g32.abs().max())


@needs_half
def test_the_solver_reaches_the_same_goal_with_float16_passes(shipped_optimizer_inputs, monkeypatch):
    opt, history, goal = shipped_optimizer_inputs
    monkeypatch.setenv("AFFORDANCE_KERNELS", "c32")
    f32 = opt.solve_fast(history, goal)
    monkeypatch.setenv("AFFORDANCE_KERNELS", "c")
    f16 = opt.solve_fast(history, goal)
    assert float((f16.wrist - goal).norm()) <= float((f32.wrist - goal).norm()) + 1e-3
    assert f16.objective <= 1.05 * f32.objective + 1e-5
    assert float((f16.future - f32.future).abs().max()) <= 5e-3


def test_the_weights_key_covers_every_weight_and_follows_a_change(net):
    """The kernels are rebuilt when a weight changes; the key they are cached under must see
    every parameter and buffer of the network."""
    every = [*net.parameters(), *net.buffers()]
    key = net._weights_key()
    assert sorted(k[0] for k in key) == sorted(t.data_ptr() for t in every)
    before = net._kernels()
    with torch.no_grad():
        net.decoder.weight_hh.add_(0.0)            # an in-place write, as an optimiser step makes
    assert net._weights_key() != key
    assert net._kernels() is not before
